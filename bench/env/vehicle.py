"""Kinematic AGV model of the paper, Sec. II-C (Eqs. 3-4).

    a_t      = throttle * A_max
    v_{t+1}  = clip(v_t + a_t dt, v_min, v_max)
    w_{t+1}  = v_{t+1} / L * tan(steer * delta_max(v_{t+1}))          (Eq. 3, as omega)
    h_{t+1}  = h_t + (w_t + w_{t+1}) / 2 * dt                          (Eq. 4, trapezoidal)
    p_{t+1}  = p_t + (v_t + v_{t+1}) / 2 * [cos, sin]((h_t + h_{t+1}) / 2) * dt

Headings are radians wrapped to [-pi, pi) (the paper's "mod 360" in degrees).
:func:`step` is scalar ``math`` on purpose: for one vehicle it is several times faster
than numpy. :func:`step_arrays` is the same model over arrays of vehicles or commands
(a planner's rollouts). :func:`throttle_for` and :func:`next_speed` are the speed
arithmetic a controller needs to reach a desired speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bench.env.config import VehicleConfig
from bench.portable import cos_sin, tan


@dataclass
class VehicleState:
    x: float  # m
    y: float  # m
    heading: float  # rad
    speed: float  # m/s
    omega: float = 0.0  # rad/s


def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def delta_max(v: float, cfg: VehicleConfig) -> float:
    """Steering limit (rad), linear from delta_max_low at v_min to delta_max_high at v_max."""
    span = cfg.v_max - cfg.v_min
    f = 0.0 if span <= 0 else min(max((v - cfg.v_min) / span, 0.0), 1.0)
    return cfg.delta_max_low + f * (cfg.delta_max_high - cfg.delta_max_low)


def min_turn_radius(cfg: VehicleConfig) -> float:
    """Smallest turning radius (m) reachable at every admissible speed (at v_max)."""
    return cfg.wheelbase / math.tan(delta_max(cfg.v_max, cfg))


def next_speed(v: float, throttle: float, cfg: VehicleConfig) -> float:
    """Speed (m/s) after one control period at ``throttle`` in [-1, 1] (Eq. 3's clip)."""
    return min(max(v + throttle * cfg.a_max * cfg.dt, cfg.v_min), cfg.v_max)


def throttle_for(v_des: float, v: float, cfg: VehicleConfig) -> float:
    """Throttle in [-1, 1] that reaches ``v_des`` (m/s) from ``v`` in one step when it can."""
    return min(max((v_des - v) / (cfg.a_max * cfg.dt), -1.0), 1.0)


def step(s: VehicleState, throttle: float, steer: float, cfg: VehicleConfig) -> VehicleState:
    """Advance the vehicle one control period; inputs are clipped to [-1, 1]."""
    throttle = min(max(throttle, -1.0), 1.0)
    steer = min(max(steer, -1.0), 1.0)
    dt = cfg.dt
    v1 = next_speed(s.speed, throttle, cfg)
    w1 = v1 / cfg.wheelbase * math.tan(steer * delta_max(v1, cfg))
    h1 = s.heading + 0.5 * (s.omega + w1) * dt
    hm = s.heading + 0.25 * (s.omega + w1) * dt  # mean heading over the step
    vm = 0.5 * (s.speed + v1)
    return VehicleState(
        x=s.x + vm * math.cos(hm) * dt,
        y=s.y + vm * math.sin(hm) * dt,
        heading=wrap_angle(h1),
        speed=v1,
        omega=w1,
    )


def step_arrays(x: np.ndarray, y: np.ndarray, heading: np.ndarray, v: np.ndarray,
                omega: np.ndarray, throttle: np.ndarray, steer: np.ndarray,
                cfg: VehicleConfig) -> tuple[np.ndarray, ...]:
    """:func:`step` over arrays (any broadcastable shapes): (x, y, heading, v, omega).

    Inputs are clipped to [-1, 1]; headings are *not* wrapped (a rollout's heading error
    is wrapped where it is used). Agrees with :func:`step` to float round-off; its
    transcendental functions are scalar ``math`` (:mod:`bench.portable`), so a rollout is
    the same on every CPU.
    """
    throttle = np.clip(throttle, -1.0, 1.0)
    steer = np.clip(steer, -1.0, 1.0)
    dt = cfg.dt
    v1 = np.clip(v + throttle * cfg.a_max * dt, cfg.v_min, cfg.v_max)
    span = cfg.v_max - cfg.v_min
    f = np.clip((v1 - cfg.v_min) / span, 0.0, 1.0) if span > 0 else np.zeros_like(v1)
    dmax = cfg.delta_max_low + f * (cfg.delta_max_high - cfg.delta_max_low)
    w1 = v1 / cfg.wheelbase * tan(steer * dmax)
    hm = heading + 0.25 * (omega + w1) * dt
    vm = 0.5 * (v + v1)
    cos, sin = cos_sin(hm)
    return (x + vm * cos * dt, y + vm * sin * dt,
            heading + 0.5 * (omega + w1) * dt, v1, w1)
