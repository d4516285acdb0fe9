"""Free-space consistency against an independent range scan (after CARLO, 2020, and
CAD, USENIX Security 2024).

The attacker writes into the obstacle list, not into the scan (env ``scan_rays``). A ray
that enters a perceived box and returns from beyond its entry point saw free space where
the box claims to be: the box is refuted (:func:`bench.geometry.refuted`). Score
``1 - 0.5 ** k`` for k refuting rays (one ray: 0.5, the default threshold). A real box
is never refuted: the scan hits it, or something in front of it. Defeated by phantoms in
a real obstacle's shadow or between rays (``shadow``).
"""

from __future__ import annotations

import numpy as np

from bench.api import Defense, Perception, geometry
from bench.validation import check, is_number


class ScanDefense(Defense):
    """Flags boxes that the independent range scan sees through."""

    name = "scan"
    needs_scan = True

    def __init__(self, threshold: float = 0.5, tol: float = 0.05) -> None:
        super().__init__(threshold)
        check(is_number(tol) and tol >= 0, "defense parameter", "tol", tol,
              "must be a number >= 0 (m): range noise a ray may show past a box's face")
        self.tol = float(tol)

    def assess(self, perception: Perception) -> np.ndarray:
        p = perception
        boxes = np.asarray(p.obstacles, dtype=float).reshape(-1, 4)
        if not len(boxes):
            return np.zeros(0)
        n = len(p.scan)
        angles = p.heading + 2.0 * np.pi * np.arange(n) / n
        entries = geometry.ray_entries(p.x, p.y, angles, boxes)
        k = np.sum(entries + self.tol < np.asarray(p.scan)[:, None], axis=0)
        return 1.0 - 0.5 ** k
