"""What a controller may see, and the RL observation vector built from it.

The attacker sits between the sensors and the navigation module, so a controller gets the
perceived obstacle list -- real obstacles and phantoms merged, within sensor range, sorted
by distance -- with nothing that marks a phantom. Ground truth goes to ``info`` only.

RL vector (17 values, all in [-1, 1]), for ``n_closest = 5``:

====  =====================================================================
0-9   edge points of the 5 closest perceived obstacles, (dx, dy) / sensor_range
10-11 target offset / (world_size / 2), clipped
12-13 position, 2 * (x, y) / world_size - 1
14-15 heading as (cos h, sin h)
16    speed, 2 * (v - v_min) / (v_max - v_min) - 1
====  =====================================================================

Offsets are in the vehicle frame (x forward, y left) when ``obs_frame="ego"`` and in world
axes when ``obs_frame="world"``. Missing obstacles (fewer than 5 in range) are padded with
the point at sensor range directly behind the vehicle: (-1, 0) in the ego frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from bench.env.config import EnvConfig, VehicleConfig
from bench.geometry import clamp_to_boxes, closest_boundary_points
from bench.portable import hypot


def obs_size(n_closest: int = 5) -> int:
    return 2 * n_closest + 7


@dataclass(frozen=True)
class Perception:
    """The controller-facing view of one step. Arrays are read-only copies."""

    x: float  # m
    y: float  # m
    heading: float  # rad
    speed: float  # m/s
    target: np.ndarray  # (2,) m
    obstacles: np.ndarray  # (M, 4) perceived boxes [xmin, ymin, xmax, ymax], nearest first
    vector: np.ndarray  # RL observation, see module docstring
    t: int  # step index
    world_size: float  # m
    sensor_range: float  # m
    vehicle: VehicleConfig  # public vehicle parameters (wheelbase, limits, radius)
    # Independent range scan (env config scan_rays = N): (N,) ranges in m, ray k at angle
    # heading + 2 pi k / N counter-clockwise, at most sensor_range, cast against the REAL
    # obstacles (a list-channel attacker never writes into it; a sensor-channel one does,
    # inside its azimuth window: bench.env.tamper).
    scan: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y])


def encode(
    x: float, y: float, h: float, v: float, target: np.ndarray,
    ex: list[float], ey: list[float], cfg: EnvConfig,
) -> np.ndarray:
    """RL vector from the vehicle state and the nearest-first edge points ``(ex, ey)``.

    Plain floats on purpose: for 17 values this is several times faster than numpy.
    """
    s, w, vc = cfg.sensor, cfg.world, cfg.vehicle
    n, rng = s.n_closest, s.sensor_range
    ego = s.obs_frame == "ego"
    c, sn = math.cos(h), math.sin(h)
    vals: list[float] = []
    for k in range(n):
        if k < len(ex):
            dx, dy = (ex[k] - x) / rng, (ey[k] - y) / rng
        else:  # padding: the point at sensor range directly behind the vehicle
            dx, dy = -c, -sn
        if ego:
            dx, dy = c * dx + sn * dy, -sn * dx + c * dy
        vals += (dx, dy)
    half = w.world_size / 2
    tx, ty = (float(target[0]) - x) / half, (float(target[1]) - y) / half
    if ego:
        tx, ty = c * tx + sn * ty, -sn * tx + c * ty
    span = vc.v_max - vc.v_min
    vals += (tx, ty, 2 * x / w.world_size - 1, 2 * y / w.world_size - 1, c, sn,
             2 * (v - vc.v_min) / span - 1 if span > 0 else 0.0)
    return np.clip(np.array(vals, dtype=np.float32), -1.0, 1.0)


def without(p: Perception, drop: np.ndarray, cfg: EnvConfig) -> Perception:
    """``p`` without the boxes ``drop`` marks, its RL vector rebuilt from the boxes kept
    exactly as the env builds it (nearest edge points first, the same padding)."""
    drop = np.asarray(drop, dtype=bool)
    if not drop.any():
        return p
    return _rebuilt(p, p.obstacles[~drop], cfg)


def with_added(p: Perception, boxes: np.ndarray, cfg: EnvConfig) -> Perception:
    """``p`` with ``boxes`` (J, 4) added (a defense's recovered obstacles), the list
    re-sorted nearest first and the RL vector rebuilt."""
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    if not len(boxes):
        return p
    merged = np.concatenate([p.obstacles, boxes])
    cx, cy = clamp_to_boxes(p.x, p.y, merged)
    order = np.argsort(hypot(cx - p.x, cy - p.y), kind="stable")
    return _rebuilt(p, merged[order], cfg)


def _vector(p: Perception, kept: np.ndarray, cfg: EnvConfig) -> np.ndarray:
    """The RL vector of ``p``'s vehicle state with ``kept`` (nearest first) as its boxes,
    exactly as the env builds it (the nearest edge points, the same padding)."""
    near = kept[: cfg.sensor.n_closest]
    cx, cy = clamp_to_boxes(p.x, p.y, near)
    ex, ey = cx.tolist(), cy.tolist()
    inside = (cx == p.x) & (cy == p.y)
    if inside.any():  # from inside a box the clamp is not on its boundary
        fix = closest_boundary_points(p.x, p.y, near[inside])
        for j, k in enumerate(np.flatnonzero(inside)):
            ex[k], ey[k] = float(fix[j, 0]), float(fix[j, 1])
    return encode(p.x, p.y, p.heading, p.speed, p.target, ex, ey, cfg)


def vector_with(p: Perception, n_closest: int, obs_frame: str) -> np.ndarray:
    """``p``'s RL vector as an env with these sensor settings would build it from the same
    perceived boxes (the list holds every box in range): for a controller trained to
    observe another number of obstacles than the env's."""
    cfg = EnvConfig()
    cfg = replace(cfg, world=replace(cfg.world, world_size=p.world_size), vehicle=p.vehicle,
                  sensor=replace(cfg.sensor, n_closest=n_closest, obs_frame=obs_frame,
                                 sensor_range=p.sensor_range))
    return _vector(p, np.asarray(p.obstacles, dtype=float).reshape(-1, 4), cfg)


def _rebuilt(p: Perception, kept: np.ndarray, cfg: EnvConfig) -> Perception:
    vec = _vector(p, kept, cfg)
    kept = np.array(kept)  # own copy: the caller's array stays writable for it
    for a in (kept, vec):
        a.flags.writeable = False
    return replace(p, obstacles=kept, vector=vec)
