"""An ambush: phantoms dropped on the optimal path when the vehicle nears its target.

An example aoi-bench attack plugin. It waits until the vehicle is within ``trigger`` m of
the target, then places ``n_phantoms`` squares on the optimal path ``lookahead`` m ahead
(the k-th ``spacing`` m further) and keeps them fixed in the world: late, close and
static, where a planner has the least room to go around. It uses only what an attacker
knows (:class:`bench.api.AttackWorld`: the real world and the optimal path) and the
vehicle's pose, and imports nothing but :mod:`bench.api`. Registered under the entry-point
group ``bench.attacks`` as ``ambush`` (see pyproject.toml).
"""

from __future__ import annotations

import math

import numpy as np

from bench.api import Attack, AttackWorld, geometry


class AmbushAttack(Attack):
    """Phantoms dropped on the optimal path, fixed, once the vehicle nears the target."""

    def __init__(self, n_phantoms: int = 1, size: float = 2.0, p_active: float = 1.0,
                 trigger: float = 12.0, lookahead: float = 4.0, spacing: float = 3.0) -> None:
        super().__init__(n_phantoms, size, p_active)
        for name, v in (("trigger", trigger), ("lookahead", lookahead), ("spacing", spacing)):
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"attack parameter {name}={v!r} is invalid: must be a number "
                                 "> 0 (m)")
        self.trigger, self.lookahead = float(trigger), float(lookahead)
        self.spacing = float(spacing)

    def reset(self, rng: np.random.Generator, world: AttackWorld) -> None:
        super().reset(rng, world)
        self.boxes: np.ndarray | None = None  # not sprung yet

    def phantoms(self, x: float, y: float, heading: float, t: int) -> np.ndarray:
        if not self.active:
            return geometry.EMPTY_BOXES
        if self.boxes is None:
            target = self.world.target
            if math.hypot(target[0] - x, target[1] - y) > self.trigger:
                return geometry.EMPTY_BOXES
            path, p = self.world.path(), np.array([x, y])
            keep = self.size / 2 + self.world.r_target  # never on the arrival zone
            centres = []
            for k in range(self.n_phantoms):
                s = self.lookahead + k * self.spacing
                c, remaining = path.ahead(p, s)
                if remaining - s >= keep:
                    centres.append(c)
            self.boxes = (geometry.squares(np.array(centres), self.size) if centres
                          else geometry.EMPTY_BOXES)
        return self.boxes
