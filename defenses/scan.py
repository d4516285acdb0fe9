"""Free-space consistency against an independent range scan (after CARLO, 2020, and
CAD, USENIX Security 2024), and recovery of what the list lacks.

A list-channel attacker writes into the obstacle list, not into the scan (env
``scan_rays``). A ray that enters a perceived box and returns from beyond its entry point
saw free space where the box claims to be: the box is refuted
(:func:`bench.geometry.refuted`). Score ``1 - 0.5 ** k`` for k refuting rays (one ray: 0.5,
the default threshold). A real box is never refuted: the scan hits it, or something in
front of it. Defeated by phantoms in a real obstacle's shadow or between rays
(``shadow``), and by a sensor-channel attacker, whose phantoms the scan sees too.

Recovery (``recovery``, on by default): scan returns that no listed box explains (none
within ``tol`` m of the hit point) come from something the list lacks -- an obstacle the
attacker hid or showed displaced. Neighbouring such returns (adjacent rays, hit points at
most ``link`` m apart) form one object, recovered as their bounding box grown by ``pad``
m. Defeated by removal at the sensor (``erase``): the scan then lacks the obstacle too.
"""

from __future__ import annotations

import itertools

import numpy as np

from bench.api import Defense, Perception, geometry, portable
from bench.validation import check, is_number


class ScanDefense(Defense):
    """Flags boxes that the independent range scan sees through, and recovers objects
    the scan sees that the list lacks."""

    name = "scan"
    needs_scan = True

    def __init__(self, threshold: float = 0.5, tol: float = 0.05, recovery: bool = True,
                 link: float = 1.0, pad: float = 0.1) -> None:
        super().__init__(threshold)
        check(is_number(tol) and tol >= 0, "defense parameter", "tol", tol,
              "must be a number >= 0 (m): range noise a ray may show past a box's face")
        check(isinstance(recovery, bool), "defense parameter", "recovery", recovery,
              "must be true or false")
        for key, val in (("link", link), ("pad", pad)):
            check(is_number(val) and val > 0, "defense parameter", key, val,
                  "must be a number > 0 (m)")
        self.tol, self.recovery = float(tol), recovery
        self.link, self.pad = float(link), float(pad)
        self._of: Perception | None = None

    def rays(self, p: Perception) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The scan's ray angles (rad), the listed boxes, and where each ray enters each
        box (:func:`bench.geometry.ray_entries`, (R, N)): once per perception, for assess
        and recover both."""
        if p is not self._of:
            n = len(p.scan)
            angles = geometry.scan_angles(p.heading, n)
            boxes = np.asarray(p.obstacles, dtype=float).reshape(-1, 4)
            entries = geometry.ray_entries(p.x, p.y, angles, boxes)
            self._cache, self._of = (angles, boxes, entries), p
        return self._cache

    def assess(self, perception: Perception) -> np.ndarray:
        p = perception
        _, boxes, entries = self.rays(p)
        if not len(boxes):
            return np.zeros(0)
        k = np.sum(entries + self.tol < np.asarray(p.scan)[:, None], axis=0)
        return 1.0 - 0.5 ** k

    def recover(self, perception: Perception) -> np.ndarray:
        p = perception
        scan = np.asarray(p.scan, dtype=float)
        if not self.recovery or not len(scan):
            return geometry.EMPTY_BOXES
        hit = scan < p.sensor_range - self.tol
        angles, boxes, entries = self.rays(p)
        if len(boxes):  # a return where a ray enters a listed box is explained by it: the
            # hit point is that close to the box (half the tolerance leaves rounding room)
            hit &= np.abs(entries.min(axis=1) - scan) > self.tol / 2
        if not hit.any():
            return geometry.EMPTY_BOXES
        idx = np.flatnonzero(hit)
        cos, sin = portable.cos_sin(angles[idx])
        hx = p.x + scan[idx] * cos
        hy = p.y + scan[idx] * sin
        if len(boxes):
            new = geometry.box_distance(hx[:, None], hy[:, None], boxes).min(axis=1) > self.tol
            if not new.any():
                return geometry.EMPTY_BOXES
            hit[idx[~new]] = False
        pts = np.zeros((len(scan), 2))
        pts[idx, 0], pts[idx, 1] = hx, hy
        return _objects(pts, hit, self.link, self.pad)


def _objects(pts: np.ndarray, hit: np.ndarray, link: float, pad: float) -> np.ndarray:
    """Bounding boxes (grown by ``pad``) of runs of adjacent rays in ``hit`` whose hit
    points are at most ``link`` apart; the scan is circular, so a run may wrap."""
    n = len(hit)
    idx = np.flatnonzero(hit)
    if len(idx) < n:  # start just after a gap, so no run is split by the wrap
        first = int(np.flatnonzero(~hit)[0])
        idx = np.roll(np.arange(n), -first)[np.roll(hit, -first)]
    runs: list[list[int]] = [[int(idx[0])]]
    for a, b in itertools.pairwise(idx):
        near = (b - a) % n == 1 and portable.norm(pts[b] - pts[a]) <= link
        if near:
            runs[-1].append(int(b))
        else:
            runs.append([int(b)])
    out = [np.concatenate([pts[r].min(axis=0) - pad, pts[r].max(axis=0) + pad]) for r in runs]
    return np.array(out)
