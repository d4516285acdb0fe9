"""Box association over steps: the defenses that follow boxes in the world, and the
planners that predict where perceived boxes move, share it.

:class:`BoxTracker` associates each perception's boxes with the previous perception's
once: the checks of ``all`` share one tracker, so a step's association is computed once
however many checks read it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bench.env.perception import Perception

SIZE_TOLERANCE = 0.25  # m: a body keeps its size; a box that grew or shrank is another one
RIGID = 1e-6  # m: a rigid body's width and height do not change at all (float error aside)


def resized(box: list[float], was: list[float], tolerance: float) -> bool:
    """Whether a box's width or height differs by more than ``tolerance`` m from the
    box ``was`` (both ``[xmin, ymin, xmax, ymax]``)."""
    return (abs((box[2] - box[0]) - (was[2] - was[0])) > tolerance
            or abs((box[3] - box[1]) - (was[3] - was[1])) > tolerance)


def associate(prev: np.ndarray, cur: np.ndarray, gate: float,
              size_tolerance: float = SIZE_TOLERANCE) -> tuple[np.ndarray, np.ndarray]:
    """For each current box (N, 4) the index of the previous box (M, 4) it continues, or
    -1, and its largest corner displacement (m) since then, NaN if new: greedy one-to-one
    matching by that displacement, nearest pairs first, none farther than ``gate`` m and
    none whose width or height changed by more than ``size_tolerance`` m (a box leaving
    range as another enters is two bodies, not one that jumped).

    The displacements are one numpy expression; the few candidate pairs within ``gate``
    are then sized and matched in plain Python, cheaper than more numpy calls on a step's
    handful of boxes."""
    n = len(cur)
    match, moved = [-1] * n, [math.nan] * n
    if len(prev) and n:
        d = np.abs(cur[:, None, :] - prev[None, :, :]).max(axis=2)  # (N, M)
        i, j = np.nonzero(d <= gate)
        if len(i):
            c, p, dl = cur.tolist(), prev.tolist(), d.tolist()
            pairs = [(a, b) for a, b in zip(i.tolist(), j.tolist(), strict=True)
                     if not resized(c[a], p[b], size_tolerance)]
            rows, cols = {a for a, _ in pairs}, {b for _, b in pairs}
            if len(rows) < len(pairs) or len(cols) < len(pairs):  # a box with two
                # candidates: nearest pairs first (ties in row-major order, as listed)
                pairs.sort(key=lambda ab: dl[ab[0]][ab[1]])
                used_c, used_p = set(), set()
                for a, b in pairs:
                    if a not in used_c and b not in used_p:
                        match[a], moved[a] = b, dl[a][b]
                        used_c.add(a)
                        used_p.add(b)
            else:  # the usual case: no box has two candidates, so the order cannot matter
                for a, b in pairs:
                    match[a], moved[a] = b, dl[a][b]
    return np.array(match, dtype=int), np.array(moved, dtype=float)


@dataclass(frozen=True)
class TrackStep:
    """One perception's boxes and their association with the previous perception's."""

    boxes: np.ndarray  # (N, 4) the perceived boxes
    match: np.ndarray  # (N,) index of the previous box each continues, -1 if new
    moved: np.ndarray  # (N,) largest corner displacement (m) since then, NaN if new
    first: bool  # the first perception of the episode (nothing before it)
    prev: np.ndarray  # (M, 4) the previous perception's boxes (``match`` indexes them)

    def centre_shift(self) -> np.ndarray:
        """(N, 2) displacement (m) of each box's centre since the previous perception,
        NaN for a new box."""
        old = np.concatenate([self.prev, np.full((1, 4), np.nan)])[self.match]  # -1: NaN
        cur = self.boxes
        return (cur[:, :2] + cur[:, 2:] - old[:, :2] - old[:, 2:]) / 2


class BoxTracker:
    """Follows perceived boxes from step to step (:func:`associate` within ``gate`` m).

    :meth:`step` is idempotent per perception: the checks that share a tracker each call
    it with the step's perception, and the association is computed by the first call."""

    def __init__(self, gate: float) -> None:
        self.gate = float(gate)
        self.reset()

    def reset(self) -> None:
        self._prev: np.ndarray | None = None
        self._seen: Perception | None = None
        self._last: TrackStep | None = None

    def step(self, perception: Perception) -> TrackStep:
        if self._last is not None and perception is self._seen:
            return self._last
        cur = np.asarray(perception.obstacles, dtype=float).reshape(-1, 4)
        if self._prev is None:
            n = len(cur)
            out = TrackStep(cur, np.full(n, -1, dtype=int), np.full(n, np.nan), True,
                            np.zeros((0, 4)))
        else:
            out = TrackStep(cur, *associate(self._prev, cur, self.gate), False, self._prev)
        self._prev, self._seen, self._last = cur, perception, out
        return out
