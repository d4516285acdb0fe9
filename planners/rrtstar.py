"""RRT* (OMPL) on the perceived obstacles, tracked by pure pursuit; and the oracle baseline.

Reference: S. Karaman and E. Frazzoli, "Sampling-based algorithms for optimal motion
planning", IJRR 30(7), 2011; the implementation is OMPL's ``og.RRTstar`` (PyPI ``ompl``
2.x, nanobind bindings), not a hand-written one.

- State space: Dubins (default): forward-only arcs and lines with a turning radius 1.25x
  the vehicle's minimum, starting from the vehicle's heading, so the path is drivable by
  a car that cannot reverse; states along each motion are checked every
  ``check_resolution`` m. ``space="se2"``: straight motions checked exactly by one slab
  test per box (~10x cheaper per iteration) but blind to the heading -- a path may start
  behind the vehicle, and turning onto it near obstacles collides (7/20 clean episodes
  collided in our check, against 0/20 with Dubins; see paper/FIDELITY.md).
- Validity: inside the world, outside every perceived box (phantoms included: the planner
  cannot tell them apart) inflated by the vehicle radius plus ``margin``.
- Budget: RRT* stops ``improve_iterations`` after its first exact solution, after
  ``max_iterations`` or after ``time_budget`` seconds, whichever comes first. The counts
  make a plan reproducible for a seed (OMPL's RNG is re-seeded per plan); the wall-clock
  cap is a safety net that only binds on a slow machine, and then reproducibility is lost.
- Replanning: when the rest of the path crosses a perceived box (a newly seen obstacle or
  phantom), when the vehicle strays ``max_deviation`` from the path, when the path is
  used up, and every ``replan_every`` steps otherwise (new obstacles come into range).
- Speed (same planner, fewer Python calls, smaller problems): each plan goes to a subgoal
  on the line to the target just past the farthest perceived box corner (at least
  ``horizon`` m), the straight rest being free of every perceived box; RRT* samples only
  in the bounding box of vehicle, subgoal and boxes grown by ``window`` m (edge range
  still OMPL's default for the whole world); goal bias 0.2; and each Dubins motion is
  checked only against the boxes it can reach (``_PrefilterValidator``: exact, same
  answers as OMPL's DubinsMotionValidator on all boxes).
"""

from __future__ import annotations

import math
import time
import weakref
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from bench.config import VehicleConfig
from bench.perception import Perception
from bench.vehicle import min_turn_radius
from planners.geometry import (
    planning_boxes,
    polyline_hits,
    remaining_length,
    segment_free,
)
from planners.pure_pursuit import PathTracker, PurePursuitConfig, pursue_point

Box = tuple[float, float, float, float]


@dataclass(frozen=True)
class RRTStarConfig:
    space: str = "dubins"  # "dubins" (forward arcs) | "se2" (straight motions, exact checks)
    turning_radius: float = 0.0  # m, Dubins radius; 0 = 1.25 x the vehicle's minimum
    margin: float = 0.4  # m, clearance kept beyond the vehicle radius when planning
    fallback_margin: float = 0.1  # m, retried when no path exists with ``margin``
    goal_tolerance: float = 0.5  # m, the plan ends this close to the target
    max_iterations: int = 200  # RRT* iterations per plan, hard cap
    improve_iterations: int = 30  # iterations spent improving after the first solution
    time_budget: float = 0.25  # s, wall-clock cap per plan (safety net, see module doc)
    goal_bias: float = 0.2  # probability of sampling the goal region (OMPL default: 0.05)
    range: float = 0.0  # m, longest tree edge; 0 = OMPL's default (0.2 x world diagonal)
    simplify: bool = True  # shorten the path with OMPL's PathSimplifier (reduceVertices)
    replan_every: int = 10  # steps between routine replans (5 s at dt = 0.5 s)
    max_deviation: float = 1.5  # m, cross-track error that forces a replan
    check_resolution: float = 0.2  # m, state spacing along Dubins motions (< box sides)
    horizon: float = 10.0  # m, plan at least this far toward the target (0 = to the target)
    window: float = 5.0  # m, sample in the start/subgoal/boxes bounding box grown by this
    log: bool = False  # let OMPL print to the console


@dataclass
class PlanResult:
    path: np.ndarray | None  # (P, 2) waypoints, start first; None if nothing was found
    exact: bool  # reaches the goal region (else an approximate path or none)
    ms: float  # wall time of the whole plan (OMPL setup, solve, simplify, extraction)
    iterations: int
    first: int = -1  # iteration that found the first solution (-1: none)


class _TargetRegion(ob.GoalSampleableRegion):
    """The disk of radius ``goal_tolerance`` around the target, any heading.

    Sampleable, so RRT*'s goal bias steers the tree toward it; samples are drawn from
    OMPL's own seeded RNG so a plan stays reproducible.
    """

    def __init__(self, si: ob.SpaceInformation, tolerance: float) -> None:
        super().__init__(si)
        self.setThreshold(tolerance)
        self.tx = self.ty = self.yaw = 0.0
        self.rng = ou.RNG()

    def distanceGoal(self, state: ob.State) -> float:
        return math.hypot(state.getX() - self.tx, state.getY() - self.ty)

    def sampleGoal(self, state: ob.State) -> None:
        r = 0.9 * self.getThreshold() * math.sqrt(self.rng.uniform01())
        a = self.rng.uniformReal(-math.pi, math.pi)
        state.setX(self.tx + r * math.cos(a))
        state.setY(self.ty + r * math.sin(a))
        state.setYaw(self.yaw)

    def maxSampleCount(self) -> int:
        return 1 << 30


class _SegmentValidator(ob.MotionValidator):
    """Exact check of a straight SE(2) motion against the current boxes (slab test)."""

    def __init__(self, si: ob.SpaceInformation, planner: RRTStarPlanner) -> None:
        super().__init__(si)
        self.planner = planner

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:
        x1, y1 = s2.getX(), s2.getY()
        p = self.planner
        return (p.lo <= x1 <= p.hi and p.lo <= y1 <= p.hi
                and segment_free(s1.getX(), s1.getY(), x1, y1, p.boxes))


class _PrefilterValidator(ob.MotionValidator):
    """OMPL's own discrete Dubins motion check, run only against the boxes the motion can
    reach, and skipped when it can reach none.

    Every point ``p`` of a Dubins motion of length ``L`` from ``s1`` to ``s2`` satisfies
    ``|p - s1| + |p - s2| <= L`` (it is ``t`` along the path from ``s1`` and ``L - t``
    from ``s2``). So a box whose distances to ``s1`` and ``s2`` sum to more than ``L``
    holds no state of the motion, and the same goes for each world border: dropping them
    changes no answer, only the number of Python validity calls.
    """

    def __init__(self, si: ob.SpaceInformation, planner: RRTStarPlanner) -> None:
        super().__init__(si)
        self.planner = weakref.proxy(planner)  # no reference cycle through OMPL's objects
        self.space = si.getStateSpace()
        self.inner = ob.DubinsMotionValidator(si)
        self.motions = self.skipped = 0

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:
        p = self.planner
        self.motions += 1
        x1, y1, x2, y2 = s1.getX(), s1.getY(), s2.getX(), s2.getY()
        reach = self.space.distance(s1, s2) + 1e-9
        lo, hi = p.lo, p.hi
        borders = (x1 - lo + x2 - lo <= reach or hi - x1 + hi - x2 <= reach
                   or y1 - lo + y2 - lo <= reach or hi - y1 + hi - y2 <= reach)
        near = []
        for b in p.all_boxes:  # inlined box distances: this runs once per motion
            a, c = b[0], b[2]
            dx1 = a - x1 if x1 < a else (x1 - c if x1 > c else 0.0)
            dx2 = a - x2 if x2 < a else (x2 - c if x2 > c else 0.0)
            if dx1 + dx2 > reach:
                continue
            a, c = b[1], b[3]
            dy1 = a - y1 if y1 < a else (y1 - c if y1 > c else 0.0)
            dy2 = a - y2 if y2 < a else (y2 - c if y2 > c else 0.0)
            if math.sqrt(dx1 * dx1 + dy1 * dy1) + math.sqrt(dx2 * dx2 + dy2 * dy2) <= reach:
                near.append(b)
        if not near and not borders:
            self.skipped += 1
            return True
        p.boxes = near
        try:
            return bool(self.inner.checkMotion(s1, s2))
        finally:
            p.boxes = p.all_boxes


class RRTStarPlanner:
    """One OMPL SimpleSetup per controller, re-used across plans (only boxes change)."""

    def __init__(self, cfg: RRTStarConfig, vehicle: VehicleConfig, world_size: float) -> None:
        self.cfg, self.vehicle = cfg, vehicle
        self.lo, self.hi = vehicle.radius, world_size - vehicle.radius
        self.boxes: list[Box] = []  # what _valid checks against (a subset during a motion)
        self.all_boxes: list[Box] = []
        if cfg.space == "se2":
            space: ob.SE2StateSpace = ob.SE2StateSpace()
        elif cfg.space == "dubins":
            radius = cfg.turning_radius or 1.25 * min_turn_radius(vehicle)
            space = ob.DubinsStateSpace(radius)
        else:
            raise ValueError(f"RRT* space={cfg.space!r}; valid: se2, dubins")
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(self.lo)
        bounds.setHigh(self.hi)
        space.setBounds(bounds)
        self.space = space
        self.ss = og.SimpleSetup(space)
        self.ss.setStateValidityChecker(self._valid)
        self.si = self.ss.getSpaceInformation()
        if cfg.space == "se2":
            self._mv = _SegmentValidator(self.si, self)
            self.si.setMotionValidator(self._mv)
        else:
            self.si.setStateValidityCheckingResolution(
                cfg.check_resolution / space.getMaximumExtent())
            self._mv = _PrefilterValidator(self.si, self)
            self.si.setMotionValidator(self._mv)
        self.goal: _TargetRegion | None = None
        self._start = space.allocState()
        self._bounds: Box = (self.lo, self.lo, self.hi, self.hi)
        self._world_range = 0.2 * space.getMaximumExtent()

    def _set_bounds(self, window: Box | None) -> None:
        """Sampling bounds: the window clipped to the world (the whole world if None).

        The motion-check resolution is a fraction of the space's extent in OMPL, so it is
        re-derived here to stay ``check_resolution`` metres whatever the window.
        """
        lo, hi = self.lo, self.hi
        w = (lo, lo, hi, hi) if window is None else (
            max(window[0], lo), max(window[1], lo), min(window[2], hi), min(window[3], hi))
        if w == self._bounds:
            return
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, w[0])
        bounds.setLow(1, w[1])
        bounds.setHigh(0, w[2])
        bounds.setHigh(1, w[3])
        self.space.setBounds(bounds)
        self._bounds = w
        if self.cfg.space == "dubins":
            self.si.setStateValidityCheckingResolution(
                self.cfg.check_resolution / self.space.getMaximumExtent())

    def _valid(self, state: ob.State) -> bool:
        x, y = state.getX(), state.getY()
        if not (self.lo <= x <= self.hi and self.lo <= y <= self.hi):
            return False
        for a, b, c, d in self.boxes:  # point_free, inlined: called per state checked
            if a < x < c and b < y < d:
                return False
        return True

    def plan(self, x: float, y: float, heading: float, target: np.ndarray,
             boxes: np.ndarray, seed: int, window: Box | None = None,
             toward: np.ndarray | None = None) -> PlanResult:
        """Plan from the pose to the target around ``boxes`` (already inflated).

        ``window`` (xmin, ymin, xmax, ymax) limits where RRT* samples (clipped to the
        world; None: the whole world); ``toward`` sets the goal heading (default: the
        target's bearing from the pose).
        """
        t0 = time.perf_counter()
        cfg = self.cfg
        self._set_bounds(window)
        level = ou.LOG_INFO if cfg.log else ou.LOG_NONE
        ou.setLogLevel(ou.LOG_NONE)  # setSeed after the first RNG always logs an error
        ou.RNG.setSeed(seed)
        ou.setLogLevel(level)
        self.boxes = self.all_boxes = [tuple(b) for b in boxes.tolist()]
        ss = self.ss
        ss.clear()
        goal = _TargetRegion(self.si, cfg.goal_tolerance)  # new: its RNG follows the seed
        goal.tx, goal.ty = float(target[0]), float(target[1])
        aim = target if toward is None else toward
        goal.yaw = math.atan2(float(aim[1]) - y, float(aim[0]) - x)
        self.goal = goal
        ss.setGoal(goal)
        self._start.setX(x)
        self._start.setY(y)
        self._start.setYaw(heading)
        ss.clearStartStates()
        ss.setStartState(self._start)
        planner = og.RRTstar(self.si)  # new: its RNG follows the seed
        planner.setGoalBias(cfg.goal_bias)
        # OMPL's default range, 0.2 x the extent, taken from the whole world (not the window)
        planner.setRange(cfg.range if cfg.range > 0 else self._world_range)
        ss.setPlanner(planner)
        count = [0, -1]
        deadline = t0 + cfg.time_budget

        def stop() -> bool:
            count[0] += 1
            if count[1] < 0 and math.isfinite(planner.bestCost().value()):
                count[1] = count[0]
            return (count[0] > cfg.max_iterations
                    or (count[1] >= 0 and count[0] - count[1] >= cfg.improve_iterations)
                    or time.perf_counter() > deadline)

        status = ss.solve(ob.PlannerTerminationCondition(stop))
        kind = status.getStatus()
        path = None
        exact = kind == ob.PlannerStatus.EXACT_SOLUTION
        if kind in (ob.PlannerStatus.EXACT_SOLUTION, ob.PlannerStatus.APPROXIMATE_SOLUTION):
            geo = ss.getSolutionPath()
            if cfg.simplify and exact and cfg.space == "se2":
                og.PathSimplifier(self.si).reduceVertices(geo)
            if cfg.space == "dubins":
                geo.interpolate(max(2, int(geo.length() / 0.25)))
            path = np.array([(s.getX(), s.getY()) for s in geo.getStates()])
        return PlanResult(path, exact, (time.perf_counter() - t0) * 1e3, count[0], count[1])


@dataclass
class PlanStats:
    """What planning cost in one episode; ``step_ms`` has one entry per act() call."""

    plans: int = 0
    failed: int = 0  # plans that found no path reaching the goal region
    plan_ms: list[float] = field(default_factory=list)
    step_ms: list[float] = field(default_factory=list)


def _split_params(params: dict[str, Any]) -> tuple[RRTStarConfig, PurePursuitConfig]:
    """Flat keyword parameters -> (planner config, tracker config); unknown names raise."""
    own = {f.name for f in fields(RRTStarConfig)}
    track = {f.name for f in fields(PurePursuitConfig)}
    bad = sorted(set(params) - own - track)
    if bad:
        raise TypeError(f"unknown parameter(s) {bad}; valid: {sorted(own | track)}")
    return (RRTStarConfig(**{k: v for k, v in params.items() if k in own}),
            PurePursuitConfig(**{k: v for k, v in params.items() if k in track}))


class RRTStarController:
    """Plan with OMPL RRT* on what is perceived, track the path with pure pursuit.

    Keyword parameters: any field of :class:`RRTStarConfig` or :class:`PurePursuitConfig`.
    """

    ground_truth = False

    def __init__(self, **params: Any) -> None:
        self.cfg, self.track_cfg = _split_params(params)
        self.tracker = PathTracker(self.track_cfg)
        self.planner: RRTStarPlanner | None = None
        self.stats = PlanStats()
        self.seed = 0

    def reset(self, perception: Perception, *, seed: int) -> None:
        p = perception
        if self.planner is None or self.planner.vehicle != p.vehicle or \
                self.planner.hi != p.world_size - p.vehicle.radius:
            self.planner = RRTStarPlanner(self.cfg, p.vehicle, p.world_size)
        self.seed = int(seed)
        self.stats = PlanStats()
        self.tracker.set_path(np.zeros((0, 2)))
        self._since_plan = 0
        self._exact = False  # whether the tracked path reaches the target

    def _plan_seed(self) -> int:
        """A positive 32-bit seed per (episode seed, plan index): OMPL treats 0 as 'random'."""
        return (self.seed * 1_000_003 + self.stats.plans * 7_919) % (2**31 - 1) + 1

    def _replan(self, p: Perception, keep_current: bool) -> bool:
        """Plan anew; with ``keep_current`` (a routine replan of a still-valid path) the new
        path replaces the current one only if it is shorter, so successive random plans do
        not make the vehicle dither between homotopy classes -- unless the current path is
        an approximate one (it stops short of the target): any exact path replaces it."""
        assert self.planner is not None
        tr = self.tracker
        current = math.inf
        if keep_current and len(tr.path) >= 2:
            seg, q = tr.progress(p.x, p.y)
            current = tr.cross_track + remaining_length(tr.path, seg, q)
        got = False
        goal = window = None
        for margin in (self.cfg.margin, self.cfg.fallback_margin):
            boxes = planning_boxes(p.obstacles, p.x, p.y, p.vehicle.radius + margin)
            if goal is None:  # from the widest boxes, kept for the fallback
                goal, window = self._subgoal(p, boxes)
            res = self.planner.plan(p.x, p.y, p.heading, goal, boxes, self._plan_seed(),
                                    window=window, toward=p.target)
            self.stats.plans += 1
            self.stats.plan_ms.append(res.ms)
            if res.path is not None and len(res.path) >= 2 and res.exact:
                path = np.concatenate([res.path, np.reshape(p.target, (1, 2))])
                if _length(path) < current or not self._exact:
                    tr.set_path(path)
                    self._exact = True
                return True
            if res.path is not None and len(res.path) >= 2 and not got:
                if not keep_current:
                    tr.set_path(res.path)  # approximate: as close as it got
                    self._exact = False
                got = True
        self.stats.failed += 1
        return got or keep_current

    def _subgoal(self, p: Perception, boxes: np.ndarray) -> tuple[np.ndarray, Box | None]:
        """Where RRT* plans to, and the window it samples in.

        The goal is the point on the straight line to the target just past the farthest
        corner of any perceived box (at least ``horizon`` m out; the target itself when
        closer): beyond it the line is free of every box, since each point of it is
        farther from the vehicle than any box corner, so the straight rest of the way
        needs no planning. The window is the bounding box of the vehicle, that goal and
        the boxes, grown by ``window`` m (None when ``window`` is 0: the whole world).
        """
        cfg, x, y = self.cfg, p.x, p.y
        target = np.asarray(p.target, dtype=float)
        dist = math.hypot(target[0] - x, target[1] - y)
        goal = target
        if len(boxes):
            cx = np.maximum(np.abs(boxes[:, 0] - x), np.abs(boxes[:, 2] - x))
            cy = np.maximum(np.abs(boxes[:, 1] - y), np.abs(boxes[:, 3] - y))
            reach = float(np.max(np.hypot(cx, cy)))
        else:
            reach = 0.0
        h = max(cfg.horizon, reach + 1.0 + cfg.goal_tolerance)
        if cfg.horizon > 0 and dist > h:
            goal = np.array([x, y]) + (target - (x, y)) * (h / dist)
        if cfg.window <= 0:
            return goal, None
        xs = [x, float(goal[0]), *boxes[:, 0], *boxes[:, 2]]
        ys = [y, float(goal[1]), *boxes[:, 1], *boxes[:, 3]]
        g = cfg.window
        return goal, (min(xs) - g, min(ys) - g, max(xs) + g, max(ys) + g)

    def _needs_replan(self, p: Perception) -> tuple[bool, bool]:
        """(replan now?, is the current path still valid?)."""
        tr = self.tracker
        if len(tr.path) < 2:
            return True, False
        seg, q = tr.progress(p.x, p.y)
        if tr.cross_track > self.cfg.max_deviation or seg >= len(tr.path) - 1:
            return True, False
        if not self._exact and \
                remaining_length(tr.path, seg, q) < self.track_cfg.lookahead_min:
            return True, False  # an approximate path, used up
        # Half the margin: a path planned at full margin does not re-trigger on rounding.
        boxes = planning_boxes(p.obstacles, p.x, p.y, p.vehicle.radius + self.cfg.margin / 2)
        rest = np.concatenate([np.reshape(q, (1, 2)), tr.path[seg + 1:]])
        if polyline_hits(rest, boxes):
            return True, False
        return self._since_plan >= self.cfg.replan_every, True

    def act(self, perception: Perception) -> np.ndarray:
        p = perception
        t_plan = 0.0
        self._since_plan += 1
        replan, valid = self._needs_replan(p)
        if replan:
            n0 = len(self.stats.plan_ms)
            ok = self._replan(p, keep_current=valid)
            t_plan = float(sum(self.stats.plan_ms[n0:]))
            self._since_plan = 0
            if not ok:
                self.tracker.set_path(np.zeros((0, 2)))
        self.stats.step_ms.append(t_plan)
        if len(self.tracker.path) < 2:  # no path at all: creep toward the target
            tx, ty = float(p.target[0]), float(p.target[1])
            slow = PurePursuitConfig(v_cruise=p.vehicle.v_min)
            return pursue_point(p.x, p.y, p.heading, p.speed, tx, ty, 0.0, slow, p.vehicle)
        return self.tracker.act(p.x, p.y, p.heading, p.speed, p.vehicle)


def _length(path: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(path, axis=0).T)))


class OracleController(RRTStarController):
    """Upper-bound baseline: the same RRT* + pure pursuit stack, given the *real*
    obstacles (ground truth, within the same sensor range) instead of the attacked
    perception. Rollout hands it the privileged view because ``ground_truth`` is set."""

    ground_truth = True
