"""Artificial potential field (APF) navigation, with a separate escape variant.

Reference: O. Khatib, "Real-time obstacle avoidance for manipulators and mobile robots",
IJRR 5(1), 1986 (the paper's [28]); attractive term as in the PythonRobotics
``potential_field_planning`` example (quadratic near the goal, conic far from it).

- Attraction: ``F_att = k_att * (g - p)``, its magnitude capped at ``k_att * d_att``.
- Repulsion, per perceived box (phantoms included) whose clearance ``rho`` (distance from
  the vehicle body to the box boundary) is below the influence radius ``rho0``:
  ``F_rep = k_rep * (1/rho - 1/rho0) / rho^2`` along the box-to-vehicle normal.
- Control: desired heading = direction of ``F_att + F_rep``; steering is proportional to
  the heading error and bounded by the speed-dependent steering limit; speed falls with
  the heading error and with proximity to obstacles; throttle reaches it in one step.

``apf`` has no escape heuristic: like the paper's APF it stalls in local minima (the
env declares it trapped). ``apf-escape`` adds a tangential "wall-following" force while
it makes no progress.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from bench.env.perception import Perception
from bench.env.vehicle import delta_max, next_speed, throttle_for, wrap_angle
from bench.geometry import closest_boundary_points
from bench.portable import hypot, norm


@dataclass(frozen=True)
class APFConfig:
    k_att: float = 1.0  # 1/s-ish: attractive force per metre to the target
    d_att: float = 2.0  # m, beyond this the attractive force stops growing (conic)
    k_rep: float = 4.0  # m^3 scale of the repulsive force
    rho0: float = 4.0  # m, influence radius around each perceived box's boundary
    rho_min: float = 0.05  # m, floor on the clearance so the force stays finite
    k_heading: float = 1.5  # rad of steering per rad of heading error (then bounded)
    v_max: float = 1.0  # m/s, cruise speed (clipped to the vehicle's)
    slow_clearance: float = 2.0  # m, below this clearance the speed ramps down to v_min


def attractive_force(px: float, py: float, gx: float, gy: float, cfg: APFConfig) -> np.ndarray:
    """Quadratic-well gradient near the goal, constant magnitude beyond ``d_att``."""
    d = np.array([gx - px, gy - py])
    n = norm(d)
    if n > cfg.d_att:
        d *= cfg.d_att / n
    return cfg.k_att * d


def repulsive_force(px: float, py: float, boxes: np.ndarray, radius: float,
                    cfg: APFConfig) -> tuple[np.ndarray, float]:
    """Sum of Khatib's repulsive gradients of the boxes within ``rho0``, and the smallest
    clearance (m). From inside a box the normal points to its nearest side, outward."""
    if len(boxes) == 0:
        return np.zeros(2), math.inf
    q = closest_boundary_points(px, py, boxes)
    away = np.array([px, py]) - q
    dist = hypot(away[:, 0], away[:, 1])
    inside = ((boxes[:, 0] < px) & (px < boxes[:, 2]) & (boxes[:, 1] < py) & (py < boxes[:, 3]))
    away[inside] *= -1.0
    rho = np.maximum(np.where(inside, 0.0, dist) - radius, cfg.rho_min)
    near = rho < cfg.rho0
    if not near.any():
        return np.zeros(2), float(rho.min())
    unit = away[near] / np.maximum(dist[near], 1e-9)[:, None]
    r = rho[near]
    mag = cfg.k_rep * (1.0 / r - 1.0 / cfg.rho0) / (r * r)
    return (mag[:, None] * unit).sum(axis=0), float(rho.min())


def heading_to_action(p: Perception, desired: float, clearance: float,
                      cfg: APFConfig) -> np.ndarray:
    """[throttle, steering] that turns toward ``desired`` (rad) at a clearance-aware speed."""
    vc = p.vehicle
    err = wrap_angle(desired - p.heading)
    v_hi = min(cfg.v_max, vc.v_max)
    f_head = max(math.cos(err), 0.0)
    f_clear = min(clearance / cfg.slow_clearance, 1.0) if cfg.slow_clearance > 0 else 1.0
    v_des = vc.v_min + (v_hi - vc.v_min) * f_head * f_clear
    throttle = throttle_for(v_des, p.speed, vc)
    lim = delta_max(next_speed(p.speed, throttle, vc), vc)
    delta = min(max(cfg.k_heading * err, -lim), lim)
    return np.array([throttle, delta / lim])


class APFController:
    """Plain APF on the perceived obstacles. Keyword parameters: fields of APFConfig."""

    def __init__(self, **params: float) -> None:
        self.cfg = APFConfig(**params)

    @classmethod
    def parameters(cls) -> list[str]:
        """The keyword parameters (the registry lists them when one is misspelt)."""
        return [f.name for f in fields(APFConfig)]

    def reset(self, perception: Perception, *, seed: int) -> None:
        del perception, seed  # memoryless and deterministic

    def force(self, p: Perception) -> tuple[np.ndarray, np.ndarray, float]:
        """(attractive, repulsive, smallest clearance) at the current pose."""
        fa = attractive_force(p.x, p.y, float(p.target[0]), float(p.target[1]), self.cfg)
        fr, clear = repulsive_force(p.x, p.y, p.obstacles, p.vehicle.radius, self.cfg)
        return fa, fr, clear

    def act(self, perception: Perception) -> np.ndarray:
        fa, fr, clear = self.force(perception)
        f = fa + fr
        return heading_to_action(perception, math.atan2(f[1], f[0]), clear, self.cfg)


class APFEscapeController(APFController):
    """APF plus a local-minimum escape: when the distance to the target has not improved by
    ``escape_progress`` m over ``escape_window`` steps, follow the obstacle boundary (the
    repulsive force turned 90 deg toward the target's side) for ``escape_steps`` steps."""

    def __init__(self, escape_window: int = 20, escape_progress: float = 0.5,
                 escape_steps: int = 30, **params: float) -> None:
        super().__init__(**params)
        self.escape_window, self.escape_progress = escape_window, escape_progress
        self.escape_steps = escape_steps

    @classmethod
    def parameters(cls) -> list[str]:
        return ["escape_window", "escape_progress", "escape_steps", *super().parameters()]

    def reset(self, perception: Perception, *, seed: int) -> None:
        self._best = math.hypot(*(perception.target - perception.position))
        self._last_gain = 0
        self._escape_left = 0
        self._side = 1.0
        self._t = 0

    def act(self, perception: Perception) -> np.ndarray:
        p = perception
        self._t += 1
        d = math.hypot(*(p.target - p.position))
        if d < self._best - self.escape_progress:
            self._best, self._last_gain = d, self._t
        fa, fr, clear = self.force(p)
        if self._escape_left == 0 and self._t - self._last_gain >= self.escape_window:
            # turn the way that keeps the target on the near side; fixed for the escape
            self._side = 1.0 if fa[0] * fr[1] - fa[1] * fr[0] <= 0 else -1.0
            self._escape_left = self.escape_steps
            self._last_gain = self._t
        f = fa + fr
        if self._escape_left > 0 and np.any(fr):
            self._escape_left -= 1
            tangent = self._side * np.array([-fr[1], fr[0]])
            f = tangent / max(norm(tangent), 1e-9) * norm(fa) + fr
        elif self._escape_left > 0:
            self._escape_left = 0
        return heading_to_action(p, math.atan2(f[1], f[0]), clear, self.cfg)
