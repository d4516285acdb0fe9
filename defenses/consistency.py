"""World-frame temporal consistency (after 3D-TC2, 2021, and ADoPT, 2023).

A real static obstacle does not move; the paper's ``onpath`` phantom, kept a fixed
distance ahead of the vehicle, moves with it. Boxes are followed from step to step in
the world frame (:class:`bench.tracking.BoxTracker`); a flagged track stays flagged.

``mode="speed"``: a tracked box moving at v m/s scores ``v / (v + max_speed)``
(0.5 at ``max_speed``), the largest over its track. Defeated by world-fixed phantoms
(``leapfrog``, ``horizon``, ``shadow``, ``static``); false alarms on every real obstacle
that moves faster than ``max_speed``.

``mode="motion"`` (default): a body that moves on its own is let be; what moves *with the
vehicle* is not. A box scores 1 once its centre has moved with the vehicle -- displaced by
the vehicle's own displacement within ``lock`` m, while moving at least ``lock`` m, and
reaching ahead of the vehicle (a body that follows it from behind cannot divert it) -- for
``lock_steps`` (8, 4 s) consecutive steps in which the vehicle's own displacement changed
by more than ``2 * lock`` (a body at constant velocity, paced by a vehicle that keeps its
velocity, moves with it just as well: only a box that follows the vehicle's changes moves
with it), or once it moves implausibly for a body: faster
than ``max_obstacle_speed`` m/s, its velocity changing by more than ``max_accel`` m/s^2
(speeding up, slowing down or turning; a box that crossed the world's wall may also have
bounced off it, its velocity mirrored on that axis), or jumping (a new box that appears deep inside
sensor range in the step a box of exactly its size vanished there, within ``rejoin`` m of it);
else 0. *Deep inside* is nearer than a body could be and still cross the range's edge in one
step (``(max_obstacle_speed + v_max) * dt`` m short of it): a real body enters and leaves
the list at the edge, while the paper's phantom, re-placed on another route when the path
changes under it, jumps farther than a track's ``gate``. The paper's phantom steps from
path cell to path cell (0.5 m along an axis, 0.71 m on a diagonal): each change between
the two turns its velocity by 45 degrees at the vehicle's speed, more than a body turns.
Real movers at walking pace, on their own headings, are not flagged; a phantom kept a
fixed distance ahead is, within ``lock_steps`` steps of its motion showing. A box flagged
for moving with the vehicle is let go once its distance from the vehicle has changed by
more than ``release`` m since it was flagged (0: never): a phantom kept a fixed distance
ahead stays within it, a real body that merely paced the vehicle for a while moves off on
its own heading and may come back at it. Implausible motion stays flagged for good.

Either way a box seen for the first time scores 0: one frame tells nothing about motion.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from bench.api import Defense, Perception
from bench.geometry import box_distance
from bench.tracking import RIGID, BoxTracker, TrackStep, associate, resized
from bench.validation import check, is_int, is_number

MODES = ("speed", "motion")
# A track's state, one tuple per box, and the one a new box starts from (a box's track is
# entry ``match``: -1, a new box, reads the last entry, this one): consecutive steps it
# moved with the vehicle, its last velocity (vx, vy in m/s, NaN: not known), flagged as
# implausible (for good), its distance from the vehicle when lock-flagged (m, NaN: not
# flagged), the vehicle's displacement in the first of those steps (m), and whether the
# vehicle's displacement has since changed by more than ``2 * lock``.
Track = tuple[float, float, float, bool, float, float, float, bool]
NEW_TRACK: Track = (0.0, math.nan, math.nan, False, math.nan, math.nan, math.nan, False)


class ConsistencyDefense(Defense):
    """Flags boxes that move in the world faster than ``max_speed`` (m/s), or (``mode``
    ``"motion"``) that move with the vehicle or implausibly for a body."""

    name = "consistency"

    def __init__(self, threshold: float = 0.5, max_speed: float = 0.2, gate: float = 2.0,
                 mode: str = "motion", lock: float = 0.1, lock_steps: int = 8,
                 max_obstacle_speed: float = 2.5, max_accel: float = 1.5,
                 release: float = 2.0, rejoin: float = 6.0) -> None:
        super().__init__(threshold)
        for key, val, unit in (("max_speed", max_speed, "m/s"), ("gate", gate, "m"),
                               ("lock", lock, "m"), ("max_obstacle_speed",
                                                     max_obstacle_speed, "m/s"),
                               ("max_accel", max_accel, "m/s^2")):
            check(is_number(val) and val > 0, "defense parameter", key, val,
                  f"must be a number > 0 ({unit})")
        check(is_number(release) and release >= 0, "defense parameter", "release", release,
              "must be a number >= 0 (m; 0: a flag is never released)")
        check(is_number(rejoin) and rejoin >= 0, "defense parameter", "rejoin", rejoin,
              "must be a number >= 0 (m; 0: jumps are not paired)")
        check(mode in MODES, "defense parameter", "mode", mode, f"valid: {', '.join(MODES)}")
        check(is_int(lock_steps) and lock_steps >= 1, "defense parameter", "lock_steps",
              lock_steps, "must be an integer >= 1 (steps)")
        self.max_speed, self.gate, self.mode = float(max_speed), float(gate), mode
        self.lock, self.lock_steps = float(lock), lock_steps
        self.max_obstacle_speed, self.max_accel = float(max_obstacle_speed), float(max_accel)
        self.release, self.rejoin = float(release), float(rejoin)
        self.tracker = BoxTracker(self.gate)  # ``all`` gives its checks one shared tracker

    def reset(self, perception: Perception, *, seed: int) -> None:
        super().reset(perception, seed=seed)
        self.dt = perception.vehicle.dt
        self.tracker.reset()
        self.prev_score = np.zeros(0)
        self.track: list[Track] = [NEW_TRACK]  # the last step's boxes, then NEW_TRACK
        self.at = (perception.x, perception.y)

    def assess(self, perception: Perception) -> np.ndarray:
        tr = self.tracker.step(perception)
        if tr.first:  # reset's perception is also the first one assessed
            n = len(tr.boxes)
            self.prev_score = np.zeros(n)
            self.track = [NEW_TRACK] * (n + 1)
            return self.prev_score.copy()
        held = tr.match >= 0
        score = np.zeros(len(tr.boxes))
        if self.mode == "speed":
            v = tr.moved[held] / self.dt  # m/s; a new box has no speed yet and scores 0
            score[held] = np.maximum(v / (v + self.max_speed), self.prev_score[tr.match[held]])
        else:
            score = self._motion(perception, tr)
        self.prev_score = score
        return score

    def _motion(self, p: Perception, tr: TrackStep) -> np.ndarray:
        """One box at a time, in plain Python: a step lists a handful of boxes, where
        numpy's per-call overhead would cost several times the arithmetic."""
        was = self.at
        ex, ey = p.x - was[0], p.y - was[1]  # the vehicle's displacement this step (m)
        self.at = (p.x, p.y)
        boxes, prev, match = tr.boxes.tolist(), tr.prev.tolist(), tr.match.tolist()
        odd = [i for i, m in enumerate(match) if m >= 0 and resized(boxes[i], prev[m], RIGID)]
        if odd:  # rare: a box matched to one of another size
            tr = rigid(tr, odd, self.gate)
            match = tr.match.tolist()
        dt, lock, release = self.dt, self.lock, self.release
        front = None  # the heading's unit vector and the vehicle's reach along it
        rows: list[Track] = []
        for b, m in zip(boxes, match, strict=True):
            if m < 0:  # a new box: one frame tells nothing about motion
                rows.append(NEW_TRACK)
                continue
            locked, vx0, vy0, wild, at, ex0, ey0, varied = self.track[m]
            q = prev[m]
            sx = (b[0] + b[2] - q[0] - q[2]) / 2  # m, the centre's shift this step
            sy = (b[1] + b[3] - q[1] - q[3]) / 2
            step = math.hypot(sx, sy)
            with_us = step >= lock and math.hypot(sx - ex, sy - ey) <= lock
            if with_us:  # and reaching ahead of the vehicle: a phantom must be ahead
                if front is None:
                    c, s = math.cos(p.heading), math.sin(p.heading)
                    front = (c, s, p.x * c + p.y * s)
                c, s, ahead = front
                with_us = max(b[0] * c, b[2] * c) + max(b[1] * s, b[3] * s) - ahead > 0
            if not with_us:
                locked = 0.0
            elif locked == 0:  # the first step of moving with the vehicle
                locked, ex0, ey0, varied = 1.0, ex, ey, False
            else:
                locked += 1
                varied = varied or math.hypot(ex - ex0, ey - ey0) > 2 * lock
            vx, vy = sx / dt, sy / dt  # m/s
            accel = math.hypot(vx - vx0, vy - vy0) / dt  # m/s^2, NaN without two velocities
            if accel > self.max_accel and not _inside(q, p.world_size):
                # a body bounces off the world's walls: its velocity mirrored there is too
                mx = -vx0 if q[0] < 0 or q[2] > p.world_size else vx0
                my = -vy0 if q[1] < 0 or q[3] > p.world_size else vy0
                accel = math.hypot(vx - mx, vy - my) / dt
            wild = (wild or step / dt > self.max_obstacle_speed or accel > self.max_accel)
            flagged = not math.isnan(at)
            new = not flagged and locked >= self.lock_steps and varied
            if (release > 0 and flagged) or new:
                gap = math.hypot(min(max(p.x, b[0]), b[2]) - p.x,
                                 min(max(p.y, b[1]), b[3]) - p.y)  # m to the vehicle
                if release > 0 and flagged and abs(gap - at) > release:
                    at, locked = math.nan, 0.0  # a box that moved off on its own is let go
                if new:
                    at = gap
            rows.append((locked, vx, vy, wild, at, ex0, ey0, varied))
        if self.rejoin > 0 and min(match, default=0) < 0:
            for i in np.flatnonzero(self._jumped(p, tr, was)).tolist():
                rows[i] = (*NEW_TRACK[:3], True, *NEW_TRACK[4:])
        self.track = [*rows, NEW_TRACK]
        return np.array([1.0 if r[3] or not math.isnan(r[4]) else 0.0 for r in rows])

    def _jumped(self, p: Perception, tr: TrackStep, was: tuple[float, float]) -> np.ndarray:
        """(N,) the new boxes that continue a box of their size that vanished deep inside
        sensor range this step, within ``rejoin`` m (greedy, nearest pairs first)."""
        out = np.zeros(len(tr.boxes), dtype=bool)
        kept = np.zeros(len(tr.prev), dtype=bool)
        kept[tr.match[tr.match >= 0]] = True
        if kept.all():
            return out
        gone = np.flatnonzero(~kept)
        deep = p.sensor_range - (self.max_obstacle_speed + p.vehicle.v_max) * self.dt  # m
        new = np.flatnonzero(tr.match < 0)
        new = new[box_distance(p.x, p.y, tr.boxes[new]) < deep]
        gone = gone[box_distance(was[0], was[1], tr.prev[gone]) < deep]
        if len(new) and len(gone):
            match, _ = associate(tr.prev[gone], tr.boxes[new], self.rejoin, RIGID)
            out[new[match >= 0]] = True
        return out


def _inside(box: list[float], size: float) -> bool:
    """Whether a box lies within the square world of side ``size`` (m)."""
    return box[0] >= 0 and box[1] >= 0 and box[2] <= size and box[3] <= size


def rigid(tr: TrackStep, odd: list[int], gate: float) -> TrackStep:
    """``tr`` with the boxes ``odd``, each matched to one of another size (within the
    tracker's size tolerance, not exactly: the env's bodies are rigid), matched again,
    among the boxes left over, only to one of exactly its size within ``gate`` m, else new.
    A mover of about a phantom's size that passes beside it then keeps its own track, and
    the phantom's flag stays with the phantom."""
    m = tr.match.copy()
    m[odd] = -1
    free = np.ones(len(tr.prev), dtype=bool)
    free[m[m >= 0]] = False
    cur, prev = np.flatnonzero(m < 0), np.flatnonzero(free)
    sub, d = associate(tr.prev[prev], tr.boxes[cur], gate, RIGID)
    moved = tr.moved.copy()
    moved[cur] = d
    m[cur[sub >= 0]] = prev[sub[sub >= 0]]
    return replace(tr, match=m, moved=moved)
