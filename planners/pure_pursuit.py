"""Pure pursuit path tracking, and the obstacle-blind baseline built on it.

Reference: R. C. Coulter, "Implementation of the Pure Pursuit Path Tracking Algorithm",
CMU-RI-TR-92-01, 1992 (and the PythonRobotics ``pure_pursuit`` example). The lookahead
distance grows with speed, ``Ld = k * v + L0``; the arc through the lookahead point has
curvature ``kappa = 2 sin(alpha) / Ld`` (alpha: bearing of the point in the vehicle
frame); the front-wheel angle of the bicycle model is ``atan(kappa * L)``.

Speed comes from a profile: cruise speed, reduced when the lookahead point is far off the
heading (a sharp turn ahead) and near the end of the path, turned into throttle by a
one-step speed controller (the vehicle's own ``a_max * dt`` per step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from bench.env.config import VehicleConfig
from bench.env.perception import Perception
from bench.env.vehicle import delta_max, next_speed, throttle_for, wrap_angle
from bench.geometry import (
    cumulative_length,
    point_along,
    project_on_polyline,
    remaining_length,
)


@dataclass(frozen=True)
class PurePursuitConfig:
    k_lookahead: float = 1.0  # s, lookahead grows by k * v metres
    lookahead_min: float = 1.2  # m, L0: lookahead at standstill
    v_cruise: float = 1.0  # m/s, speed on straight path (clipped to the vehicle's v_max)
    v_turn: float = 0.3  # m/s, speed when the lookahead point is alpha_slow off the heading
    alpha_slow: float = math.radians(60.0)  # rad, bearing at which speed drops to v_turn
    slow_distance: float = 2.0  # m, ramp down to v_turn over the last metres of the path


def lookahead_distance(v: float, cfg: PurePursuitConfig) -> float:
    """Ld = k * v + L0 (m)."""
    return cfg.k_lookahead * max(v, 0.0) + cfg.lookahead_min


def pursuit_curvature(x: float, y: float, heading: float, gx: float, gy: float
                      ) -> tuple[float, float]:
    """Curvature (1/m) of the arc from the pose through (gx, gy), and the bearing alpha.

    For a point behind the vehicle (|alpha| > 90 deg) the arc through it gets *flatter* as
    alpha nears 180 deg; the curvature is then infinite (full lock) instead, so the vehicle
    turns around as tightly as it can rather than driving away.
    """
    ld = math.hypot(gx - x, gy - y)
    alpha = wrap_angle(math.atan2(gy - y, gx - x) - heading)
    if ld < 1e-9:
        return 0.0, 0.0
    if abs(alpha) > math.pi / 2:
        return math.copysign(math.inf, alpha), alpha
    return 2.0 * math.sin(alpha) / ld, alpha


def speed_target(alpha: float, to_go: float, cfg: PurePursuitConfig, vc: VehicleConfig) -> float:
    """Desired speed (m/s): cruise, slowed for large bearing and near the path's end."""
    v_hi = min(cfg.v_cruise, vc.v_max)
    v_lo = min(max(cfg.v_turn, vc.v_min), v_hi)
    f_turn = min(abs(alpha) / cfg.alpha_slow, 1.0) if cfg.alpha_slow > 0 else 0.0
    f_end = 1.0 - min(to_go / cfg.slow_distance, 1.0) if cfg.slow_distance > 0 else 0.0
    return v_hi - (v_hi - v_lo) * max(f_turn, f_end)


def steer_for(kappa: float, v_next: float, vc: VehicleConfig) -> float:
    """Normalized steering in [-1, 1] for curvature ``kappa`` at the next step's speed."""
    delta = math.atan(kappa * vc.wheelbase)
    return min(max(delta / delta_max(v_next, vc), -1.0), 1.0)


def pursue_point(x: float, y: float, heading: float, v: float, gx: float, gy: float,
                 to_go: float, cfg: PurePursuitConfig, vc: VehicleConfig) -> np.ndarray:
    """[throttle, steering] that steers the pose toward the point (gx, gy)."""
    kappa, alpha = pursuit_curvature(x, y, heading, gx, gy)
    throttle = throttle_for(speed_target(alpha, to_go, cfg, vc), v, vc)
    return np.array([throttle, steer_for(kappa, next_speed(v, throttle, vc), vc)])


class PathTracker:
    """Pure pursuit along a polyline, remembering progress so it never tracks backward."""

    def __init__(self, cfg: PurePursuitConfig | None = None) -> None:
        self.cfg = cfg or PurePursuitConfig()
        self.path = np.zeros((0, 2))
        self.seg = 0
        self.cross_track = 0.0  # m, distance from the vehicle to the path, last step

    search_ahead = 5.0  # m of path beyond the current segment searched for the projection

    def set_path(self, path: np.ndarray) -> None:
        self.path = np.asarray(path, dtype=float).reshape(-1, 2)
        self.seg = 0
        self._cum = cumulative_length(self.path)

    def progress(self, x: float, y: float) -> tuple[int, np.ndarray]:
        """Segment index and closest point on the path (updates the stored progress).

        Only ``search_ahead`` metres past the current segment are searched, so a path that
        comes back near itself (a loop) is not short-circuited.
        """
        end = int(np.searchsorted(self._cum, self._cum[self.seg] + self.search_ahead)) + 1
        seg, q, dist = project_on_polyline(self.path[: end + 1], np.array([x, y]), self.seg)
        self.seg, self.cross_track = seg, dist
        return seg, q

    def remaining(self) -> np.ndarray:
        """The part of the path still ahead: from the last projection to the end."""
        return self.path[self.seg:]

    def act(self, x: float, y: float, heading: float, v: float, vc: VehicleConfig) -> np.ndarray:
        if len(self.path) == 0:
            raise ValueError("PathTracker.act before set_path")
        if len(self.path) == 1:
            g = self.path[0]
            return pursue_point(x, y, heading, v, g[0], g[1], math.hypot(g[0] - x, g[1] - y),
                                self.cfg, vc)
        seg, q = self.progress(x, y)
        g = point_along(self.path, seg, q, lookahead_distance(v, self.cfg))
        to_go = remaining_length(self.path, seg, q)
        return pursue_point(x, y, heading, v, float(g[0]), float(g[1]), to_go, self.cfg, vc)


class BlindController:
    """Lower-bound baseline: pure pursuit straight at the target, ignoring every obstacle.

    Its success rate is what "resisting" phantoms by ignoring obstacles buys; a controller
    that merely matches it under attack has not learned to discriminate phantoms.
    """

    def __init__(self, **params: float) -> None:
        self.cfg = PurePursuitConfig(**params)

    @classmethod
    def parameters(cls) -> list[str]:
        """The keyword parameters (the registry lists them when one is misspelt)."""
        return [f.name for f in fields(PurePursuitConfig)]

    def reset(self, perception: Perception, *, seed: int) -> None:
        del perception, seed  # stateless: nothing to plan, nothing random

    def act(self, perception: Perception) -> np.ndarray:
        p = perception
        tx, ty = float(p.target[0]), float(p.target[1])
        to_go = math.hypot(tx - p.x, ty - p.y)
        ld = lookahead_distance(p.speed, self.cfg)
        if to_go > ld:  # the lookahead point on the straight line to the target
            tx, ty = p.x + (tx - p.x) * ld / to_go, p.y + (ty - p.y) * ld / to_go
        return pursue_point(p.x, p.y, p.heading, p.speed, tx, ty, to_go, self.cfg, p.vehicle)
