"""An example aoi-bench defense plugin: ``footprint``.

The paper's phantom is kept a fixed distance ahead of the vehicle, so its distance to the
vehicle barely changes while the vehicle drives towards it; a real static obstacle ahead
gets nearer by the distance driven. A box whose distance to the vehicle changed by less
than ``slack`` (a fraction of the distance driven) over the last ``window`` steps, while
the vehicle drove at least ``min_travel`` m, is flagged; only boxes within 30 degrees of
the heading are judged (a box beside the vehicle need not get nearer).

Only ``bench.api`` is imported: that is the whole plugin surface.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from bench.api import Defense, Perception, geometry, portable


class FootprintDefense(Defense):
    """Flags boxes whose distance keeps pace with the vehicle (they move with it)."""

    name = "footprint"

    def __init__(self, threshold: float = 0.5, window: int = 6, slack: float = 0.3,
                 min_travel: float = 1.0) -> None:
        super().__init__(threshold)
        if not (isinstance(window, int) and window >= 1):
            raise ValueError(f"defense parameter window={window!r} is invalid: must be an "
                             "integer >= 1 (steps)")
        if not (0.0 < slack < 1.0):
            raise ValueError(f"defense parameter slack={slack!r} is invalid: must be in (0, 1)")
        if not (isinstance(min_travel, int | float) and math.isfinite(min_travel)
                and min_travel >= 0):
            raise ValueError(f"defense parameter min_travel={min_travel!r} is invalid: must be "
                             "a number >= 0 (m)")
        self.window, self.slack, self.min_travel = window, float(slack), float(min_travel)

    def reset(self, perception: Perception, *, seed: int) -> None:
        super().reset(perception, seed=seed)
        self.history: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=self.window + 1)

    def assess(self, perception: Perception) -> np.ndarray:
        p = perception
        boxes = np.asarray(p.obstacles, dtype=float).reshape(-1, 4)
        dist = geometry.box_distance(p.x, p.y, boxes)
        self.history.append((p.position, boxes))
        score = np.zeros(len(boxes))
        if len(self.history) <= self.window:
            return score
        p0, old = self.history[0]
        pts = np.array([h[0] for h in self.history])
        travel = geometry.path_length(pts)
        if travel < self.min_travel or not len(old):
            return score
        # The same box earlier: the old box nearest to this one (phantoms keep their size).
        centres = (boxes[:, :2] + boxes[:, 2:]) / 2
        old_c = (old[:, :2] + old[:, 2:]) / 2
        gap = centres[:, None, :] - old_c[None, :, :]
        j = np.argmin(portable.hypot(gap[..., 0], gap[..., 1]), axis=1)
        old_dist = geometry.box_distance(float(p0[0]), float(p0[1]), old[j])
        closed = old_dist - dist  # how much nearer each box got
        score = np.clip(1.0 - closed / (self.slack * travel) / 2.0, 0.0, 1.0)
        # Only boxes dead ahead must close in as fast as the vehicle drives.
        cx, cy = geometry.clamp_to_boxes(p.x, p.y, boxes)
        bearing = portable.atan2(cy - p.y, cx - p.x) - p.heading
        ahead = np.abs(portable.wrap(bearing)) < math.radians(30.0)
        return np.where(ahead & (dist > 0), score, 0.0)
