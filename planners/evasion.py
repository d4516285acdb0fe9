"""Evasion of moving obstacles: a safety filter over constant-command rollouts.

Reference: the sampling of the Dynamic Window Approach (D. Fox, W. Burgard, S. Thrun,
"The Dynamic Window Approach to Collision Avoidance", IEEE RAM 4(1), 1997), judged
against obstacles moved at their velocities (the time-aware check that a geometric
RRT* path lacks): each candidate command is held for ``horizon`` s and simulated with
the vehicle's own model (:func:`bench.env.vehicle.step_arrays`); every box moves on at
its constant velocity. The tracker's command passes when its rollout keeps ``clearance``
m from every box for the whole horizon; otherwise the candidate whose first violation
comes latest wins, ties going to the command nearest the tracker's. The vehicle cannot
stop (v_min > 0), so "brake" means v_min and the escape is mostly sideways.
"""

from __future__ import annotations

import numpy as np

from bench.env.config import VehicleConfig
from bench.env.vehicle import step_arrays
from bench.portable import hypot

__all__ = ["CANDIDATES", "evade", "first_violation"]

# (throttle, steering) pairs tried besides the tracker's own: full brake, hold, full
# throttle, each with nine steering commands across the range.
CANDIDATES = np.array([(t, s) for t in (-1.0, 0.0, 1.0) for s in np.linspace(-1, 1, 9)])


def first_violation(pose: tuple[float, float, float, float, float], commands: np.ndarray,
                    boxes: np.ndarray, velocities: np.ndarray, steps: int, clearance: float,
                    vc: VehicleConfig) -> np.ndarray:
    """Per command (K, 2) held for ``steps`` control periods from ``pose`` (x, y, heading,
    speed, omega): the first step whose position comes within ``clearance`` m of a box
    moved on at its velocity (N, 2) m/s, or ``steps + 1`` when none does."""
    k = len(commands)
    x, y, h, v, w = (np.full(k, float(c)) for c in pose)
    first = np.full(k, steps + 1)
    if not len(boxes):
        return first
    for i in range(1, steps + 1):
        x, y, h, v, w = step_arrays(x, y, h, v, w, commands[:, 0], commands[:, 1], vc)
        shift = np.tile(velocities * (i * vc.dt), 2)  # (N, 4): both corners move
        b = boxes + shift
        dx = np.maximum(np.maximum(b[None, :, 0] - x[:, None], x[:, None] - b[None, :, 2]), 0)
        dy = np.maximum(np.maximum(b[None, :, 1] - y[:, None], y[:, None] - b[None, :, 3]), 0)
        near = (hypot(dx, dy) < clearance).any(axis=1)
        first[near & (first > steps)] = i
    return first


def evade(pose: tuple[float, float, float, float, float], command: np.ndarray,
          boxes: np.ndarray, velocities: np.ndarray, horizon: float, clearance: float,
          vc: VehicleConfig) -> np.ndarray:
    """The tracker's ``command`` [throttle, steering] when it stays clear of the moving
    boxes over ``horizon`` s, else the candidate that stays clear longest (nearest the
    tracker's command among equals). Static boxes (zero velocity) count too: an escape
    must not swerve into a wall."""
    command = np.clip(np.asarray(command, dtype=float), -1.0, 1.0)
    steps = max(1, round(horizon / vc.dt))
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    velocities = np.asarray(velocities, dtype=float).reshape(-1, 2)
    if not len(boxes) or not np.any(velocities):
        return command  # a static world: the plan already keeps clear
    if first_violation(pose, command[None], boxes, velocities, steps, clearance, vc)[0] > steps:
        return command  # the usual case: one rollout, not the 28 candidates'
    cands = np.concatenate([command[None], CANDIDATES])
    first = first_violation(pose, cands, boxes, velocities, steps, clearance, vc)
    best = first == first.max()
    dist = np.abs(cands - command).sum(axis=1)
    dist[~best] = np.inf
    return cands[int(np.argmin(dist))]
