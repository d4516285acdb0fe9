"""The navigation field's per-episode metrics, computed from a driven trajectory.

One place defines them, with units; :func:`bench.harness.rows.episode_row` writes them to
``episodes.csv`` and :func:`bench.analysis.metrics.summarize` gives their intervals.

- ``unsafe_share``: share of the driven steps ending within ``safety_distance`` m of a
  real obstacle (clearance = distance to its nearest box minus the vehicle radius), the
  "time in the unsafe region" of MRPB (J. Wen et al., "MRPB 1.0: A Unified Benchmark for
  the Evaluation of Mobile Robot Local Planning Approaches", ICRA 2021).
- ``speed_jerk`` (m/s^3): mean |d^2 v / dt^2| over the episode, v the speed (the
  longitudinal jerk); ``steer_jerk`` (rad/s^3): mean |d^2 w / dt^2|, w the yaw rate the
  steering produced; both by finite differences at the control period (smoothness, as
  Bench-MR reports it: E. Heiden et al., RA-L 2021).
- ``mean_curvature`` (1/m): total absolute heading change over the driven path length.
- ``barn_score``: 1_success x OT / clip(AT, 2 OT, 8 OT), OT the shortest path's length at
  v_max, AT the episode's time (steps x dt): the BARN Challenge's navigation metric
  (D. Perille et al., "Benchmarking Metric Ground Navigation", SSRR 2020; its ``run.py``
  clips at 2 and 8 OT), so at most 0.5.
- ``struck_collision``: the episode ended in a collision that the obstacle did: over
  the last step, the box hit closed the gap toward the vehicle faster than the vehicle
  closed it (a mover ran into a vehicle that cannot stop: v_min > 0). Counted apart from
  the collisions a controller drove into.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from bench.env.config import VehicleConfig
from bench.geometry import box_distance, clamp_to_boxes, path_length
from bench.portable import dot2, norm, wrap

__all__ = ["NAV_COLUMNS", "NO_NAV", "SAFETY_DISTANCE", "NavMetrics", "barn_score", "clearances",
           "mean_curvature", "nav_metrics", "speed_jerk", "steer_jerk", "struck"]

SAFETY_DISTANCE = 0.5  # m, default clearance below which a step counts as unsafe
BARN_CLIP = (2.0, 8.0)  # AT is clipped to [2 OT, 8 OT] (the BARN Challenge's run.py)



@dataclass(frozen=True)
class NavMetrics:
    """The field's metrics of one episode (:func:`nav_metrics`); the defaults: none."""

    unsafe_share: float = math.nan
    speed_jerk: float = math.nan
    steer_jerk: float = math.nan
    mean_curvature: float = math.nan
    barn_score: float = math.nan
    struck_collision: bool = False


NAV_COLUMNS = tuple(f.name for f in fields(NavMetrics))
NO_NAV: dict[str, Any] = asdict(NavMetrics())


def _boxes(obstacles: list[np.ndarray], t: int) -> np.ndarray:
    """The real boxes at pose ``t``: one entry for a static world, else one per pose."""
    return np.reshape(obstacles[min(t, len(obstacles) - 1)], (-1, 4))


def clearances(poses: np.ndarray, obstacles: list[np.ndarray], radius: float) -> np.ndarray:
    """Per pose (T+1,): distance (m) to the nearest real box minus ``radius``."""
    out = np.full(len(poses), math.inf)
    for t, (x, y) in enumerate(np.asarray(poses)[:, :2]):
        b = _boxes(obstacles, t)
        if len(b):
            out[t] = float(box_distance(x, y, b).min()) - radius
    return out


def _mean_abs_second_derivative(x: np.ndarray, dt: float) -> float:
    """Mean |d^2 x / dt^2| of a series sampled every ``dt`` s (NaN under 3 samples)."""
    d2 = np.diff(np.asarray(x, dtype=float), n=2)
    return math.fsum(np.abs(d2).tolist()) / len(d2) / dt**2 if len(d2) else math.nan


def speed_jerk(speeds: np.ndarray, dt: float) -> float:
    """Mean |d^2 v / dt^2| (m/s^3) of a speed series sampled every ``dt`` s."""
    return _mean_abs_second_derivative(speeds, dt)


def steer_jerk(headings: np.ndarray, dt: float) -> float:
    """Mean |d^2 w / dt^2| (rad/s^3), w the yaw rate of a heading series every ``dt`` s."""
    w = wrap(np.diff(np.asarray(headings, dtype=float))) / dt
    return _mean_abs_second_derivative(w, dt)


def mean_curvature(poses: np.ndarray) -> float:
    """Total absolute heading change (rad) over the driven length (m), in 1/m."""
    p = np.asarray(poses, dtype=float)
    length = path_length(p[:, :2])
    turn = math.fsum(np.abs(wrap(np.diff(p[:, 2]))).tolist())
    return turn / length if length > 0 else math.nan


def barn_score(success: bool, shortest_path: float, steps: int, vc: VehicleConfig) -> float:
    """1_success x OT / clip(AT, 2 OT, 8 OT); NaN when the shortest path is unknown."""
    if not (math.isfinite(shortest_path) and shortest_path > 0):
        return math.nan
    ot = shortest_path / vc.v_max
    at = steps * vc.dt
    return float(success) * ot / min(max(at, BARN_CLIP[0] * ot), BARN_CLIP[1] * ot)


def struck(poses: np.ndarray, obstacles: list[np.ndarray], dt: float) -> bool:
    """Whether the box nearest the last pose closed the last step's gap toward the
    vehicle faster than the vehicle did (see the module docstring)."""
    t = len(poses) - 1
    if t < 1 or len(obstacles) < 2:
        return False  # a static world: nothing moves into the vehicle
    now, before = _boxes(obstacles, t), _boxes(obstacles, t - 1)
    if not len(now) or len(now) != len(before):
        return False
    x, y = poses[t, :2]
    i = int(np.argmin(box_distance(x, y, now)))
    px, py = poses[t - 1, :2]
    cx, cy = clamp_to_boxes(px, py, before[i:i + 1])
    gap = np.array([cx[0] - px, cy[0] - py])
    n = gap / max(norm(gap), 1e-9)  # from the vehicle toward the box
    box_v = ((now[i, :2] + now[i, 2:]) - (before[i, :2] + before[i, 2:])) / 2 / dt
    car_v = (poses[t, :2] - poses[t - 1, :2]) / dt
    return bool(-dot2(box_v, n) > dot2(car_v, n))


def nav_metrics(poses: np.ndarray, obstacles: list[np.ndarray], outcome: str,
                shortest_path: float, vc: VehicleConfig,
                safety_distance: float = SAFETY_DISTANCE) -> NavMetrics:
    """The metrics of one episode."""
    poses = np.asarray(poses, dtype=float)
    steps = len(poses) - 1
    clear = clearances(poses[1:], obstacles[1:] if len(obstacles) > 1 else obstacles,
                       vc.radius)
    return NavMetrics(
        unsafe_share=float((clear < safety_distance).mean()) if steps else math.nan,
        speed_jerk=speed_jerk(poses[:, 3], vc.dt),
        steer_jerk=steer_jerk(poses[:, 2], vc.dt),
        mean_curvature=mean_curvature(poses),
        barn_score=barn_score(outcome == "success", shortest_path, steps, vc),
        struck_collision=outcome == "collision" and struck(poses, obstacles, vc.dt))
