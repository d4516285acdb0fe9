"""Pop-in: an object appearing inside space already observed free (after the free-space
arguments of CARLO, 2020, applied over time).

The obstacle list reports every box within sensor range, so the disk of sensor range
around each past position was observed, and whatever no box covered there was free. A
real static obstacle can only enter the list at the edge of that disk, in space never
seen; a phantom injected ahead of the vehicle appears in space seen empty a moment ago.

Kept on a world grid (``resolution`` m cells): ``seen`` (cell centres within ``sensor_range -
margin`` of an earlier position) and ``covered`` (inside a box perceived earlier). A box
that continues a box of the previous step (:class:`bench.tracking.BoxTracker`) keeps its
track's score; a new one scores the fraction of its cells that were seen and not covered.
The first perception scores 0 (nothing was seen before it). Defeated by phantoms present
from the first step (``onpath``, ``static``, then tracked) and by phantoms that first
appear beyond what was seen (``horizon``); false alarms on moving real obstacles whose
track is lost, or that walk into space seen free.

``entry`` (m, default 2; 0 = off): a new box whose nearest point is at least ``sensor_range
- entry`` from the vehicle scores 0. Every real body, static or moving, enters the list
across the sensor's edge, at most (v_max + its own speed) x dt inside it per step; so a
box that appears within that band is an arrival, not a pop-in, wherever space was seen.

``corroborate`` (deg, default 11: a spoofer's 10 degree window and a margin; 0 = off):
read the range scan where the env has one, and let a box be (score 0, for good along its
track) once no ray passes through it and the rays that return at its face (within ``tol``
m) span more than that. A real body the sensor attacker hid (``erase``) reappears as a
pop-in when it grows wider than the window the attacker can write in, and the scan shows
it across more than the window a step or two later; a phantom in the list has no return,
and a sensor phantom none outside its window. Without it, the reappearing body keeps its
pop-in score and is dropped as the vehicle closes in.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from bench.api import Defense, Perception
from bench.env.tamper import angular_span
from bench.geometry import box_distance, ray_entries, refuted, scan_angles
from bench.tracking import BoxTracker
from bench.validation import check, is_number


class PopInDefense(Defense):
    """Flags new boxes that appear inside space already seen free."""

    name = "popin"

    def __init__(self, threshold: float = 0.5, resolution: float = 0.25, margin: float = 0.5,
                 gate: float = 2.0, entry: float = 2.0, corroborate: float = 11.0,
                 tol: float = 0.05) -> None:
        super().__init__(threshold)
        for key, val in (("resolution", resolution), ("gate", gate)):
            check(is_number(val) and val > 0, "defense parameter", key, val,
                  "must be a number > 0 (m)")
        for key, val in (("margin", margin), ("entry", entry), ("tol", tol)):
            check(is_number(val) and val >= 0, "defense parameter", key, val,
                  "must be a number >= 0 (m)")
        check(is_number(corroborate) and 0 <= corroborate < 180, "defense parameter",
              "corroborate", corroborate, "must be a number in [0, 180) (deg)")
        self.resolution, self.margin = float(resolution), float(margin)
        self.gate, self.entry = float(gate), float(entry)
        self.corroborate, self.tol = float(corroborate), float(tol)
        self.tracker = BoxTracker(self.gate)  # ``all`` gives its checks one shared tracker
        # ``all`` also gives it the scan check's ray entries (p -> angles, boxes, entries)
        self.rays: Callable[[Perception], tuple[np.ndarray, ...]] | None = None

    def reset(self, perception: Perception, *, seed: int) -> None:
        super().reset(perception, seed=seed)
        n = int(np.ceil(perception.world_size / self.resolution))
        self.seen = np.zeros((n, n), dtype=bool)  # [ix, iy]
        radius = max(perception.sensor_range - self.margin - self.resolution / np.sqrt(2), 0.0)
        k = int(radius / self.resolution) + 1
        off = np.arange(-k, k + 1) * self.resolution
        self.disk = off[:, None] ** 2 + off[None, :] ** 2 <= radius**2
        self.covered = np.zeros((n, n), dtype=bool)
        self.tracker.reset()
        self.prev_score: list[float] = []
        self.at: tuple[int, int] | None = None  # the vehicle's cell when last marked seen

    def _cells(self, box: list[float]) -> tuple[tuple[slice, slice], int]:
        """The grid's cells whose centre lies inside ``box`` (at least the one under its
        centre), and how many such cells the box has in all: a part beyond the world's
        edge has no cells here and counts as never seen (it never was)."""
        n, r = self.seen.shape[0], self.resolution
        x0, y0, x1, y1 = box
        lo = [math.ceil(x0 / r - 0.5), math.ceil(y0 / r - 0.5)]
        hi = [math.floor(x1 / r - 0.5), math.floor(y1 / r - 0.5)]
        if hi[0] < lo[0] or hi[1] < lo[1]:
            lo = hi = [math.floor((x0 + x1) / 2 / r), math.floor((y0 + y1) / 2 / r)]
        total = (hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1)
        a = [min(max(v, 0), n) for v in lo]
        b = [min(max(v + 1, 0), n) for v in hi]
        return (slice(a[0], max(a[0], b[0])), slice(a[1], max(a[1], b[1]))), total

    def _see(self, x: float, y: float) -> None:
        """Mark the disk around the vehicle's cell seen: a mask made once, of radius
        ``sensor_range - margin`` minus half a cell diagonal around the cell's centre, so
        that every marked cell centre is within ``sensor_range - margin`` of the vehicle."""
        n, k = self.seen.shape[0], self.disk.shape[0] // 2
        ci, cj = int(x / self.resolution), int(y / self.resolution)
        if self.at == (ci, cj):  # the same disk again: nothing new is seen
            return
        self.at = (ci, cj)
        i0, j0 = max(0, ci - k), max(0, cj - k)
        i1, j1 = min(n, ci + k + 1), min(n, cj + k + 1)
        if i0 >= i1 or j0 >= j1:
            return
        m = self.disk[i0 - (ci - k): i1 - (ci - k), j0 - (cj - k): j1 - (cj - k)]
        self.seen[i0:i1, j0:j1] |= m

    def _seen_by_scan(self, p: Perception, boxes: np.ndarray, which: np.ndarray
                      ) -> np.ndarray:
        """Whether the scan shows each of ``boxes``, the perceived boxes of mask ``which``:
        no ray passes through it (returns beyond its face), and the rays that return at
        its face span more than ``corroborate`` degrees (a nearer body may hide the rest)."""
        scan = np.asarray(p.scan, dtype=float)
        if self.rays is not None:  # inside ``all``: the scan check's entries, per box
            angles, _, every = self.rays(p)
            entries = every[:, which]
        else:
            angles = scan_angles(p.heading, len(scan))
            entries = ray_entries(p.x, p.y, angles, boxes)  # (R, N), inf where a ray misses
        at_face = np.abs(entries - scan[:, None]) <= self.tol
        mid, _ = angular_span(p.x, p.y, boxes)
        rel = np.degrees((angles[:, None] - mid[None, :] + np.pi) % (2 * np.pi) - np.pi)
        lo = np.where(at_face, rel, np.inf).min(axis=0)
        hi = np.where(at_face, rel, -np.inf).max(axis=0)
        return ~refuted(entries, scan, self.tol) & (hi - lo > self.corroborate)

    def assess(self, perception: Perception) -> np.ndarray:
        # per box in plain Python: a step lists a handful of boxes
        p = perception
        tr = self.tracker.step(p)
        cur = tr.boxes
        listed = cur.tolist()
        if tr.first:
            score = [0.0] * len(listed)
        else:  # a box keeps its track's score; a new one is judged below
            was = self.prev_score
            match = tr.match.tolist()
            score = [was[m] if m >= 0 else 0.0 for m in match]
            new = [i for i, m in enumerate(match) if m < 0]
            if self.entry > 0 and new:  # an arrival across the sensor's edge is let be
                near = box_distance(p.x, p.y, cur[new]) < p.sensor_range - self.entry
                new = [i for i, ok in zip(new, near.tolist(), strict=True) if ok]
            for i in new:
                cells, total = self._cells(listed[i])
                free = self.seen[cells] & ~self.covered[cells]
                score[i] = float(free.sum()) / total
        if self.corroborate > 0 and len(p.scan) and max(score, default=0.0) > 0:
            # the scan shows it: a real body (one the attacker hid), now or since it grew
            suspect = np.array(score) > 0
            seen = np.flatnonzero(suspect)[self._seen_by_scan(p, cur[suspect], suspect)]
            for i in seen.tolist():
                score[i] = 0.0
        for box, moved in zip(listed, tr.moved.tolist(), strict=True):
            if moved != 0.0:  # a box that has not moved covers nothing new
                self.covered[self._cells(box)[0]] = True
        self._see(p.x, p.y)
        self.prev_score = score
        return np.array(score)
