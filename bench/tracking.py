"""Box association over steps: the defenses that follow boxes in the world, and the
planners that predict where perceived boxes move, share it.

:class:`BoxTracker` associates each perception's boxes with the previous perception's
once: the checks of ``all`` share one tracker, so a step's association is computed once
however many checks read it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.env.perception import Perception

SIZE_TOLERANCE = 0.25  # m: a body keeps its size; a box that grew or shrank is another one
RIGID = 1e-6  # m: a rigid body's width and height do not change at all (float error aside)


def associate(prev: np.ndarray, cur: np.ndarray, gate: float,
              size_tolerance: float = SIZE_TOLERANCE) -> tuple[np.ndarray, np.ndarray]:
    """For each current box (N, 4) the index of the previous box (M, 4) it continues, or
    -1, and its largest corner displacement (m) since then, NaN if new: greedy one-to-one
    matching by that displacement, nearest pairs first, none farther than ``gate`` m and
    none whose width or height changed by more than ``size_tolerance`` m (a box leaving
    range as another enters is two bodies, not one that jumped)."""
    match, moved = np.full(len(cur), -1, dtype=int), np.full(len(cur), np.nan)
    if len(prev) == 0 or len(cur) == 0:
        return match, moved
    d = np.abs(cur[:, None, :] - prev[None, :, :]).max(axis=2)  # (N, M)
    wh_cur, wh_prev = cur[:, 2:] - cur[:, :2], prev[:, 2:] - prev[:, :2]  # widths, heights
    d[np.abs(wh_cur[:, None, :] - wh_prev[None, :, :]).max(axis=2) > size_tolerance] = np.inf
    near = d <= gate
    if (near.sum(axis=0) <= 1).all() and (near.sum(axis=1) <= 1).all():
        # the usual case: no box has two candidates, so the greedy order cannot matter
        i, j = np.nonzero(near)
        match[i], moved[i] = j, d[i, j]
        return match, moved
    m = len(prev)
    used_c, used_p = [False] * len(cur), [False] * m
    for k in np.argsort(d, axis=None, kind="stable").tolist():
        i, j = divmod(k, m)
        dij = float(d[i, j])
        if dij > gate:
            break
        if not used_c[i] and not used_p[j]:
            match[i], moved[i] = j, dij
            used_c[i] = used_p[j] = True
    return match, moved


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
