"""A dynamic-window-approach (DWA) controller, packaged as an aoi-bench plugin.

Reference: D. Fox, W. Burgard, S. Thrun, "The dynamic window approach to collision
avoidance", IEEE RAM 4(1), 1997, adapted to the paper's car-like model: the "window" is
a grid of [throttle, steering] commands, each held for ``horizon`` steps and rolled out
with the vehicle model (vectorized over commands); a rollout whose body comes within
``min_clearance`` of a perceived box is rejected, the rest are scored on heading to the
target, clearance and speed.

It uses only the public API a third-party controller may use (:mod:`bench.api`): the
Perception it is given, the vehicle model and the box geometry. Registered under the
entry-point group ``bench.controllers`` as ``dwa`` (see pyproject.toml).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from bench.api import Perception, geometry, portable, vehicle


@dataclass(frozen=True)
class DWAConfig:
    n_throttle: int = 5  # throttle samples in [-1, 1]
    n_steer: int = 11  # steering samples in [-1, 1]
    horizon: int = 6  # steps each command is held for (3 s at dt = 0.5 s)
    w_heading: float = 1.0  # weight of the final bearing to the target (rad)
    w_clearance: float = 0.4  # weight of the smallest clearance, capped at clear_cap (m)
    w_speed: float = 0.3  # weight of the final speed (m/s)
    clear_cap: float = 2.0  # m, clearance beyond this earns nothing more
    min_clearance: float = 0.3  # m, rollouts closer than this to a box are rejected


class DWAController:
    """Dynamic window over [throttle, steering]; keyword parameters: fields of DWAConfig."""

    def __init__(self, **params: float) -> None:
        self.cfg = DWAConfig(**params)  # type: ignore[arg-type]
        t = np.linspace(-1.0, 1.0, self.cfg.n_throttle)
        s = np.linspace(-1.0, 1.0, self.cfg.n_steer)
        self.commands = np.array(np.meshgrid(t, s)).reshape(2, -1).T  # (K, 2)

    @classmethod
    def parameters(cls) -> list[str]:
        """The keyword parameters: ``bench`` lists them when one is misspelt."""
        return [f.name for f in fields(DWAConfig)]

    def reset(self, perception: Perception, *, seed: int) -> None:
        del perception, seed  # deterministic and memoryless

    def _rollout(self, p: Perception) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (H, K, 2), final headings and speeds (K,) of every command."""
        cmd, k = self.commands, len(self.commands)
        x, y = np.full(k, p.x), np.full(k, p.y)
        h, v, w = np.full(k, p.heading), np.full(k, p.speed), np.zeros(k)
        pts = []
        for _ in range(self.cfg.horizon):
            x, y, h, v, w = vehicle.step_arrays(x, y, h, v, w, cmd[:, 0], cmd[:, 1], p.vehicle)
            pts.append(np.stack([x, y], axis=1))
        return np.array(pts), h, v

    def act(self, perception: Perception) -> np.ndarray:
        p, cfg = perception, self.cfg
        pts, h, v = self._rollout(p)
        b = p.obstacles
        if len(b):
            d = geometry.box_distance(pts[..., 0, None], pts[..., 1, None], b)  # (H, K, N)
            clear = d.min(axis=(0, 2)) - p.vehicle.radius
        else:
            clear = np.full(len(self.commands), np.inf)
        end = pts[-1]
        bearing = portable.atan2(p.target[1] - end[:, 1], p.target[0] - end[:, 0])
        err = np.abs(portable.wrap(bearing - h))
        score = (-cfg.w_heading * err + cfg.w_clearance * np.minimum(clear, cfg.clear_cap)
                 + cfg.w_speed * v)
        score = np.where(clear < cfg.min_clearance, -np.inf, score)
        if not np.isfinite(score).any():  # boxed in: take the command that keeps most room
            score = clear
        return self.commands[int(np.argmax(score))].copy()
