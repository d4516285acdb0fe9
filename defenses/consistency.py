"""World-frame temporal consistency (after 3D-TC2, 2021, and ADoPT, 2023).

A real static obstacle does not move; the paper's ``onpath`` phantom, kept a fixed
distance ahead of the vehicle, moves with it. Boxes are followed from step to step in
the world frame (:class:`defenses.tracking.BoxTracker`); a box whose corners move faster
than ``max_speed`` scores above 0.5 and its track stays flagged.

Score of a tracked box moving at v m/s: ``v / (v + max_speed)`` (0.5 at ``max_speed``),
the largest over its track. A box seen for the first time scores 0: one frame tells
nothing about motion. Defeated by world-fixed phantoms (``leapfrog``, ``horizon``,
``shadow``, ``static``); false alarms on real obstacles moving faster than ``max_speed``.
"""

from __future__ import annotations

import numpy as np

from bench.api import Defense, Perception
from bench.validation import check, is_number
from defenses.tracking import BoxTracker


class ConsistencyDefense(Defense):
    """Flags boxes that move in the world faster than ``max_speed`` (m/s)."""

    name = "consistency"

    def __init__(self, threshold: float = 0.5, max_speed: float = 0.2, gate: float = 2.0
                 ) -> None:
        super().__init__(threshold)
        check(is_number(max_speed) and max_speed > 0, "defense parameter", "max_speed",
              max_speed, "must be a number > 0 (m/s)")
        check(is_number(gate) and gate > 0, "defense parameter", "gate", gate,
              "must be a number > 0 (m)")
        self.max_speed, self.gate = float(max_speed), float(gate)
        self.tracker = BoxTracker(self.gate)  # ``all`` gives its checks one shared tracker

    def reset(self, perception: Perception, *, seed: int) -> None:
        super().reset(perception, seed=seed)
        self.dt = perception.vehicle.dt
        self.tracker.reset()
        self.prev_score = np.zeros(0)

    def assess(self, perception: Perception) -> np.ndarray:
        tr = self.tracker.step(perception)
        if tr.first:  # reset's perception is also the first one assessed
            self.prev_score = np.zeros(len(tr.boxes))
            return self.prev_score.copy()
        held = tr.match >= 0
        v = tr.moved[held] / self.dt  # m/s; a new box has no speed yet and scores 0
        score = np.zeros(len(tr.boxes))
        score[held] = np.maximum(v / (v + self.max_speed), self.prev_score[tr.match[held]])
        self.prev_score = score
        return score
