"""OMPL RRT* on axis-aligned boxes: the planning half of the ``rrtstar`` controller.

Reference: S. Karaman and E. Frazzoli, "Sampling-based algorithms for optimal motion
planning", IJRR 30(7), 2011; the implementation is OMPL's ``og.RRTstar`` (PyPI ``ompl``
2.x, nanobind bindings). The choices (state space, budget, window, prefiltered motion
checks) are described in :mod:`planners.rrtstar`.
"""


from __future__ import annotations

import math
import time
import weakref
from dataclasses import dataclass

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from bench.env.config import VehicleConfig
from bench.env.vehicle import min_turn_radius
from bench.geometry import Box, segment_free

GOAL_SAMPLE_SHRINK = 0.9  # goal samples within this fraction of the goal radius (no rim hits)
PATH_SPACING = 0.25  # m, spacing of the states a Dubins solution is interpolated to


@dataclass(frozen=True)
class RRTStarConfig:
    space: str = "dubins"  # "dubins" (forward arcs) | "se2" (straight motions, exact checks)
    turning_radius: float = 0.0  # m, Dubins radius; 0 = 1.25 x the vehicle's minimum
    margin: float = 0.4  # m, clearance kept beyond the vehicle radius when planning
    fallback_margin: float = 0.1  # m, retried when no path exists with ``margin``
    goal_tolerance: float = 0.5  # m, the plan ends this close to the target
    max_iterations: int = 200  # RRT* iterations per plan, hard cap
    improve_iterations: int = 30  # iterations spent improving after the first solution
    # s, wall-clock safety limit per plan: a plan still running after this long ends the
    # episode as an ``error`` row naming the limit (PlanTimeLimit), never a shorter plan
    plan_limit_s: float = 60.0
    goal_bias: float = 0.2  # probability of sampling the goal region (OMPL default: 0.05)
    range: float = 0.0  # m, longest tree edge; 0 = OMPL's default (0.2 x world diagonal)
    simplify: bool = True  # shorten the path with OMPL's PathSimplifier (reduceVertices)
    replan_every: int = 10  # steps between routine replans (5 s at dt = 0.5 s)
    max_deviation: float = 1.5  # m, cross-track error that forces a replan
    check_resolution: float = 0.2  # m, state spacing along Dubins motions (< box sides)
    horizon: float = 10.0  # m, plan at least this far toward the target (0 = to the target)
    window: float = 5.0  # m, sample in the start/subgoal/boxes bounding box grown by this
    log: bool = False  # let OMPL print to the console
    # s, plan around each perceived box swept along its estimated velocity for this long
    # (planners.rrtstar.predicted_boxes); 0 = the snapshot of perceived boxes (the paper's)
    predict: float = 0.0
    # s, horizon of the moving-obstacle safety filter (planners.evasion): the tracker's
    # command is checked against the boxes moved on at their estimated velocities and
    # replaced by an escape when it would come too close; 0 = off (the paper's)
    evade: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.plan_limit_s, int | float) and math.isfinite(self.plan_limit_s)
                and self.plan_limit_s > 0):
            raise ValueError(f"RRT* plan_limit_s must be a number > 0 (s), got "
                             f"{self.plan_limit_s!r}")
        for name in ("max_iterations", "improve_iterations"):
            val = getattr(self, name)
            if not (isinstance(val, int) and not isinstance(val, bool) and val >= 1):
                raise ValueError(f"RRT* {name} must be an integer >= 1, got {val!r}")


@dataclass
class PlanResult:
    path: np.ndarray | None  # (P, 2) waypoints, start first; None if nothing was found
    exact: bool  # reaches the goal region (else an approximate path or none)
    ms: float  # wall time of the whole plan (OMPL setup, solve, simplify, extraction)
    iterations: int
    first: int = -1  # iteration that found the first solution (-1: none)
    check_ms: float = 0.0  # of ``ms``, inside the Python motion checks (measured only)


class PlanTimeLimit(RuntimeError):
    """A plan ran past ``RRTStarConfig.plan_limit_s``: the episode becomes an ``error`` row."""


class _Budget:
    """RRT*'s termination condition: counted iterations (``max_iterations``, and
    ``improve_iterations`` after the first exact solution); the wall clock is read only
    against ``plan_limit_s``, and a plan that reaches it is an error, never a result."""

    def __init__(self, planner: og.RRTstar, cfg: RRTStarConfig) -> None:
        self.planner, self.cfg = planner, cfg
        self.count, self.first, self.late = 0, -1, False
        self.deadline = time.perf_counter() + cfg.plan_limit_s

    def __call__(self) -> bool:
        self.count += 1
        if self.first < 0 and math.isfinite(self.planner.bestCost().value()):
            self.first = self.count
        cfg = self.cfg
        if self.count > cfg.max_iterations or \
                (self.first >= 0 and self.count - self.first >= cfg.improve_iterations):
            return True
        self.late = time.perf_counter() > self.deadline  # measured, only ever an error
        return self.late

    def raise_if_late(self) -> None:
        if self.late:
            raise PlanTimeLimit(
                f"RRT* plan stopped by its wall-clock safety limit (plan_limit_s = "
                f"{self.cfg.plan_limit_s:g} s) after {self.count} of at most "
                f"{self.cfg.max_iterations} iterations; its budget is counted, so the row "
                "would differ: raise the limit")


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
        r = GOAL_SAMPLE_SHRINK * self.getThreshold() * math.sqrt(self.rng.uniform01())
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
        self.seconds = 0.0  # spent in checkMotion, measured for ``bench perf`` only

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:
        t0 = time.perf_counter()
        x1, y1 = s2.getX(), s2.getY()
        p = self.planner
        ok = (p.lo <= x1 <= p.hi and p.lo <= y1 <= p.hi
              and segment_free(s1.getX(), s1.getY(), x1, y1, p.boxes))
        self.seconds += time.perf_counter() - t0
        return ok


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
        self.seconds = 0.0  # spent in checkMotion, measured for ``bench perf`` only

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:
        t0 = time.perf_counter()
        try:
            return self._check(s1, s2)
        finally:
            self.seconds += time.perf_counter() - t0

    def _check(self, s1: ob.State, s2: ob.State) -> bool:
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
        budget = _Budget(planner, cfg)
        checked = self._mv.seconds
        status = ss.solve(ob.PlannerTerminationCondition(budget))
        checked = (self._mv.seconds - checked) * 1e3
        budget.raise_if_late()
        kind = status.getStatus()
        path = None
        exact = kind == ob.PlannerStatus.EXACT_SOLUTION
        if kind in (ob.PlannerStatus.EXACT_SOLUTION, ob.PlannerStatus.APPROXIMATE_SOLUTION):
            geo = ss.getSolutionPath()
            if cfg.simplify and exact and cfg.space == "se2":
                og.PathSimplifier(self.si).reduceVertices(geo)
            if cfg.space == "dubins":
                geo.interpolate(max(2, int(geo.length() / PATH_SPACING)))
            path = np.array([(s.getX(), s.getY()) for s in geo.getStates()])
        return PlanResult(path, exact, (time.perf_counter() - t0) * 1e3, budget.count,
                          budget.first, checked)


