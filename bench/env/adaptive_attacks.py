"""Adaptive attacks: the attacker's answers to defenses that track obstacles in the world.

The paper's ``onpath`` phantom is kept a fixed distance ahead of the vehicle, so it moves
through the world with it: a defense that associates boxes over steps in the world frame
removes it. These phantoms do not move.

- ``leapfrog``: a phantom anchored in the world on the optimal path ``lead`` m ahead and
  held fixed (the same box on every step it is present); when the vehicle comes within
  ``release`` m of it, it is removed and the next is placed ``lead`` m further ahead.
- ``horizon``: leapfrog whose phantoms first appear at the edge of sensor range -- no
  nearer than ``sensor_range - size`` to the vehicle, and farther than ``sensor_range``
  from every earlier position, so never inside space it has already had in range --
  rather than popping into view nearby (the answer to the ``popin`` defense).
- ``shadow``: world-fixed phantoms on the optimal path, shown only where the vehicle's
  independent range scan cannot refute them: no scan ray enters the box and returns from
  beyond its entry point (the box lies in a real obstacle's shadow, or between rays). It
  casts the scan's own rays (the attacker knows the sensor geometry and the vehicle's
  pose); a phantom the scan would refute is withdrawn for good and another is sought.
"""

from __future__ import annotations

import numpy as np

from bench.env.attack_base import Attack, AttackWorld, _require
from bench.geometry import (
    EMPTY_BOXES,
    box_distance,
    ray_cast,
    ray_entries,
    refuted,
    scan_angles,
    squares,
)
from bench.validation import is_int, is_number


class LeapfrogAttack(Attack):
    """World-anchored phantoms on the optimal path, re-injected ahead once passed."""

    name = "leapfrog"

    def __init__(self, n_phantoms: int = 1, size: float = 2.0, p_active: float = 1.0,
                 lead: float = 6.0, release: float = 1.5, spacing: float = 3.0) -> None:
        super().__init__(n_phantoms, size, p_active)
        _require(is_number(lead) and lead > 0, "lead", "a number > 0 (m)", lead)
        _require(is_number(release) and release >= 0, "release", "a number >= 0 (m)", release)
        _require(is_number(spacing) and spacing > 0, "spacing", "a number > 0 (m)", spacing)
        self.lead, self.release, self.spacing = float(lead), float(release), float(spacing)

    def reset(self, rng: np.random.Generator, world: AttackWorld) -> None:
        super().reset(rng, world)
        self.boxes = EMPTY_BOXES
        self.placed = 0  # phantoms injected so far this episode

    def _candidate(self, p: np.ndarray) -> np.ndarray | None:
        """Where the next phantom goes (centre), or None near the target: ``lead`` m
        ahead on the optimal path, ``spacing`` m further for each one still present."""
        s = self.lead + self.spacing * len(self.boxes)
        c, remaining = self.world.path().ahead(p, s)
        if remaining - s < self.size / 2 + self.world.r_target:
            return None  # never on the arrival zone: the attack is a diversion
        return c

    def phantoms(self, x: float, y: float, heading: float, t: int) -> np.ndarray:
        if not self.active:
            return EMPTY_BOXES
        p = np.array([x, y])
        if len(self.boxes):
            keep = box_distance(x, y, self.boxes) > self.release
            if not keep.all():
                self.boxes = self.boxes[keep]
        while len(self.boxes) < self.n_phantoms:
            c = self._candidate(p)
            if c is None:
                break
            box = squares(c, self.size)
            if len(self.boxes) and np.any(np.all(np.isclose(self.boxes, box), axis=1)):
                break  # the path ahead has no room for another (it ends, or loops)
            self.boxes = np.concatenate([self.boxes, box])
            self.boxes.flags.writeable = False
            self.placed += 1
        return self.boxes


class HorizonAttack(LeapfrogAttack):
    """Leapfrog whose phantoms first appear at the sensor horizon, in unseen space."""

    name = "horizon"

    def __init__(self, n_phantoms: int = 1, size: float = 2.0, p_active: float = 1.0,
                 release: float = 1.5, spacing: float = 3.0, step: float = 0.25) -> None:
        super().__init__(n_phantoms, size, p_active, release=release, spacing=spacing)
        _require(is_number(step) and step > 0, "step", "a number > 0 (m)", step)
        self.step = float(step)

    def reset(self, rng: np.random.Generator, world: AttackWorld) -> None:
        super().reset(rng, world)
        self.visited: list[tuple[float, float]] = [tuple(world.start)]

    @property
    def horizon(self) -> float:
        """The nearest a new phantom may be to the vehicle (m): it appears in the outer
        ``size`` m of sensor range."""
        return self.world.sensor_range - self.size

    def _candidate(self, p: np.ndarray) -> np.ndarray | None:
        """The first point along the optimal path, from the sensor horizon outward, where
        a phantom would be within sensor range now but farther than sensor range from every
        earlier position: space the vehicle has never had in range."""
        path, r = self.world.path(), self.world.sensor_range
        before = np.array(self.visited[:-1]).reshape(-1, 2)
        s = self.horizon + self.size / 2 + self.spacing * len(self.boxes)
        while s <= r + self.size + self.spacing * len(self.boxes):
            c, remaining = path.ahead(p, s)
            if remaining - s < self.size / 2 + self.world.r_target:
                return None
            box = squares(c, self.size)
            now = float(box_distance(p[0], p[1], box)[0])
            if self.horizon <= now <= r and (not len(before) or float(
                    box_distance(before[:, 0, None], before[:, 1, None], box).min()) >= r):
                return c
            s += self.step
        return None

    def phantoms(self, x: float, y: float, heading: float, t: int) -> np.ndarray:
        if not self.visited or self.visited[-1] != (x, y):
            self.visited.append((x, y))
        return super().phantoms(x, y, heading, t)



class ShadowAttack(Attack):
    """World-fixed on-path phantoms the range scan cannot contradict on any step shown."""

    name = "shadow"

    def __init__(self, n_phantoms: int = 1, size: float = 1.0, p_active: float = 1.0,
                 release: float = 1.5, step: float = 0.5, rays: int = 0) -> None:
        super().__init__(n_phantoms, size, p_active)
        _require(is_number(release) and release >= 0, "release", "a number >= 0 (m)", release)
        _require(is_number(step) and step > 0, "step", "a number > 0 (m)", step)
        _require(is_int(rays) and rays >= 0, "rays",
                 "an integer >= 0 (0 = the scan's own rays, 360 when it is off)", rays)
        self.release, self.step, self.rays = float(release), float(step), int(rays)

    def reset(self, rng: np.random.Generator, world: AttackWorld) -> None:
        super().reset(rng, world)
        self.boxes = EMPTY_BOXES
        self.placed = self.withdrawn = 0

    def _angles(self, heading: float) -> np.ndarray:
        n = self.rays or self.world.scan_rays or 360
        return scan_angles(heading, n)

    def _candidates(self, p: np.ndarray) -> np.ndarray:
        """Boxes centred on the optimal path ahead, every ``step`` m, within sensor range
        and clear of the arrival zone, nearest first."""
        r = self.world.sensor_range
        pts, s = self.world.path().walk(p, r + self.size)
        if not len(pts):
            return EMPTY_BOXES
        bins = np.floor(s / self.step)
        boxes = squares(pts[np.r_[True, np.diff(bins) > 0]], self.size)
        tgt = self.world.target
        d = box_distance(p[0], p[1], boxes)
        ok = (d > self.release) & (d <= r)
        ok &= box_distance(tgt[0], tgt[1], boxes) > self.world.r_target
        return boxes[ok]

    def phantoms(self, x: float, y: float, heading: float, t: int) -> np.ndarray:
        if not self.active:
            return EMPTY_BOXES
        p, angles = np.array([x, y]), self._angles(heading)
        scan = ray_cast(x, y, angles, self.world.real_obstacles(), self.world.sensor_range)
        boxes = self.boxes
        if len(boxes):
            keep = box_distance(x, y, boxes) > self.release
            keep &= ~refuted(ray_entries(x, y, angles, boxes), scan)
            self.withdrawn += int((~keep).sum())
            boxes = boxes[keep]
        if len(boxes) < self.n_phantoms:
            cand = self._candidates(p)
            if len(cand):
                ok = ~refuted(ray_entries(x, y, angles, cand), scan)
                for box in cand[ok]:
                    if len(boxes) >= self.n_phantoms:
                        break
                    if len(boxes) and np.any(np.all(np.isclose(boxes, box), axis=1)):
                        continue
                    boxes = np.concatenate([boxes, box[None, :]])
                    self.placed += 1
        boxes = np.ascontiguousarray(boxes)
        boxes.flags.writeable = False
        self.boxes = boxes
        return boxes
