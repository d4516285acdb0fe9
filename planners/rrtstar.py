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
- Budget: counted, never timed. RRT* stops ``improve_iterations`` after its first exact
  solution or after ``max_iterations``, whichever comes first, so a plan is a function of
  its inputs and seed (OMPL's RNG is re-seeded per plan) on any machine, however slow or
  loaded. Its wall time is measured (``PlanStats.plan_ms``, the rows' decision times);
  ``plan_limit_s`` is a safety limit that turns a plan running past it into an ``error``
  row (:class:`planners.ompl_rrtstar.PlanTimeLimit`), never into a shorter plan.
- Replanning: when the rest of the path crosses a perceived box (a newly seen obstacle or
  phantom), when the vehicle strays ``max_deviation`` from the path, when the path is
  used up, and every ``replan_every`` steps otherwise (new obstacles come into range).
- Moving obstacles (``predict`` > 0, the ``rrtstar-predict`` variant): perceived boxes are
  followed from step to step (:class:`bench.tracking.BoxTracker`), each box's velocity
  estimated from its centre's displacement (halved-weight running mean), and the planner
  and the path check see every box swept along its velocity over ``predict`` seconds
  (:func:`predicted_boxes`). Sweeping rather than a time-aware validity check: OMPL's
  geometric RRT* plans in (x, y, heading), without time, and a swept box costs nothing per
  check; it is conservative (the whole sweep is blocked at once). The sweep alone leaves
  a mover that crosses the path in time unanswered, so ``evade`` > 0 adds the time-aware
  part as a safety filter on each command (:func:`planners.evasion.evade`: constant-
  command rollouts against the boxes moved on at their velocities). Only the perception
  is used, never ground truth: a phantom that moves with the vehicle is swept ahead of it
  too. ``oracle`` and ``rrtstar-predict`` have both on (:class:`MotionAware`).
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
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from bench.env.perception import Perception
from bench.env.vehicle import delta_max
from bench.geometry import (
    Box,
    clamp_to_boxes,
    path_length,
    planning_boxes,
    polyline_hits,
    remaining_length,
)
from bench.portable import hypot
from bench.tracking import BoxTracker
from planners.evasion import evade
from planners.ompl_rrtstar import RRTStarConfig, RRTStarPlanner
from planners.pure_pursuit import PathTracker, PurePursuitConfig, pursue_point

__all__ = ["MotionAware", "OracleController", "PlanStats", "PredictiveRRTStarController",
           "RRTStarConfig", "RRTStarController", "RRTStarPlanner", "predicted_boxes"]

TRACK_GATE = 2.0  # m, largest corner displacement per step that continues a box's track
VELOCITY_WEIGHT = 0.5  # weight of the newest displacement in the running velocity mean
# m/s, slower is at rest: a static box's centre shift is round-off (~1e-14 m/s), which must
# not switch prediction or evasion on in a static world
MIN_SPEED = 1e-6


def predicted_boxes(boxes: np.ndarray, velocities: np.ndarray, horizon: float, x: float,
                    y: float) -> np.ndarray:
    """Each box (N, 4) grown to cover its sweep along ``velocities`` (N, 2) m/s over
    ``horizon`` s; a sweep that would cover the vehicle at (x, y) is cut to the box as it
    is now (planning around a box that contains the start is impossible)."""
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    shift = np.asarray(velocities, dtype=float).reshape(-1, 2) * horizon
    moved = np.concatenate([boxes[:, :2] + shift, boxes[:, 2:] + shift], axis=1)
    swept = np.concatenate([np.minimum(boxes[:, :2], moved[:, :2]),
                            np.maximum(boxes[:, 2:], moved[:, 2:])], axis=1)
    if len(swept):
        cx, cy = clamp_to_boxes(x, y, swept)
        inside = (cx == x) & (cy == y)
        swept[inside] = boxes[inside]
    return swept


@dataclass
class PlanStats:
    """What planning cost in one episode."""

    plans: int = 0
    failed: int = 0  # plans that found no path reaching the goal region
    plan_ms: list[float] = field(default_factory=list)  # wall time of each (re)plan
    check_ms: list[float] = field(default_factory=list)  # of it, in the motion checks
    iterations: list[int] = field(default_factory=list)  # RRT* iterations of each plan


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

    @classmethod
    def parameters(cls) -> list[str]:
        """The keyword parameters (the registry lists them when one is misspelt)."""
        return [f.name for f in (*fields(RRTStarConfig), *fields(PurePursuitConfig))]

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
        self.motion = BoxTracker(TRACK_GATE)
        self.velocity = np.zeros((0, 2))  # m/s, per box of the last perception
        self.boxes = np.asarray(p.obstacles, dtype=float).reshape(-1, 4)
        self.perceived = self.boxes
        self._steer = 0.0  # last steering command, for the yaw rate the filter starts from

    def _obstacles(self, p: Perception) -> np.ndarray:
        """The boxes this step plans around: the perceived ones, or with ``predict`` their
        sweeps along the estimated velocities."""
        boxes = np.asarray(p.obstacles, dtype=float).reshape(-1, 4)
        self.perceived = boxes
        if self.cfg.predict <= 0 and self.cfg.evade <= 0:
            return boxes
        step = self.motion.step(p)
        v = np.nan_to_num(step.centre_shift() / p.vehicle.dt, nan=0.0)
        held = step.match >= 0
        if held.any() and len(self.velocity):
            v[held] = VELOCITY_WEIGHT * v[held] + (1 - VELOCITY_WEIGHT) * \
                self.velocity[step.match[held]]
        v[hypot(v[:, 0], v[:, 1]) < MIN_SPEED] = 0.0
        self.velocity = v
        if self.cfg.predict <= 0:
            return boxes
        return predicted_boxes(boxes, v, self.cfg.predict, p.x, p.y)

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
            boxes = planning_boxes(self.boxes, p.x, p.y, p.vehicle.radius + margin)
            if goal is None:  # from the widest boxes, kept for the fallback
                goal, window = self._subgoal(p, boxes)
            res = self.planner.plan(p.x, p.y, p.heading, goal, boxes, self._plan_seed(),
                                    window=window, toward=p.target)
            self.stats.plans += 1
            self.stats.plan_ms.append(res.ms)
            self.stats.check_ms.append(res.check_ms)
            self.stats.iterations.append(res.iterations)
            if res.path is not None and len(res.path) >= 2 and res.exact:
                path = np.concatenate([res.path, np.reshape(p.target, (1, 2))])
                if path_length(path) < current or not self._exact:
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
            reach = float(np.max(hypot(cx, cy)))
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
        boxes = planning_boxes(self.boxes, p.x, p.y, p.vehicle.radius + self.cfg.margin / 2)
        rest = np.concatenate([np.reshape(q, (1, 2)), tr.path[seg + 1:]])
        if polyline_hits(rest, boxes):
            return True, False
        return self._since_plan >= self.cfg.replan_every, True

    def act(self, perception: Perception) -> np.ndarray:
        p = perception
        self._since_plan += 1
        self.boxes = self._obstacles(p)
        replan, valid = self._needs_replan(p)
        if replan:
            ok = self._replan(p, keep_current=valid)
            self._since_plan = 0
            if not ok:
                self.tracker.set_path(np.zeros((0, 2)))
        if len(self.tracker.path) < 2:  # no path at all: creep toward the target
            tx, ty = float(p.target[0]), float(p.target[1])
            slow = PurePursuitConfig(v_cruise=p.vehicle.v_min)
            a = pursue_point(p.x, p.y, p.heading, p.speed, tx, ty, 0.0, slow, p.vehicle)
        else:
            a = self.tracker.act(p.x, p.y, p.heading, p.speed, p.vehicle)
        if self.cfg.evade > 0:
            a = self._evade(p, a)
        return a

    def _evade(self, p: Perception, a: np.ndarray) -> np.ndarray:
        """The command after the moving-obstacle safety filter (:func:`evade`), against
        the perceived boxes as they are now, moving on at their estimated velocities."""
        vc = p.vehicle
        omega = p.speed / vc.wheelbase * math.tan(self._steer * delta_max(p.speed, vc))
        a = evade((p.x, p.y, p.heading, p.speed, omega), a, self.perceived, self.velocity,
                  self.cfg.evade, vc.radius + self.cfg.fallback_margin, vc)
        self._steer = float(np.clip(a[1], -1.0, 1.0))
        return a


class MotionAware(RRTStarController):
    """The RRT* stack with its moving-obstacle options on by default: boxes swept along
    their estimated velocities for ``PREDICT`` s when planning, and the evasion filter
    over ``EVADE`` s (planners.evasion) on every command. Both are exact no-ops in a
    static world (zero velocities), so static levels give the snapshot planner's rows."""

    PREDICT = 3.0  # s, sweep: 3 m at walking pace, 6 steps at dt = 0.5 s
    EVADE = 4.0  # s, filter horizon: a 1 m/s mover 10 m out (sensor range) meets a vehicle
    # closing at 1 m/s in 5 s, so 4 s leaves a step to react; 3 s let 2 of 100 more collide

    def __init__(self, **params: Any) -> None:
        super().__init__(**{"predict": self.PREDICT, "evade": self.EVADE, **params})


class OracleController(MotionAware):
    """Upper-bound baseline: the same RRT* + pure pursuit stack, given the *real*
    obstacles (ground truth, within the same sensor range) instead of the attacked
    perception, and planning against their motion (:class:`MotionAware`: the velocities
    their positions show, exact after one step for the env's constant-velocity movers).
    Rollout hands it the privileged view because ``ground_truth`` is set. ``predict=0,
    evade=0`` gives the snapshot oracle."""

    ground_truth = True


class PredictiveRRTStarController(MotionAware):
    """``rrtstar-predict``: the paper's RRT* stack planning around perceived boxes swept
    along their estimated motion and evading what would still come too close
    (:class:`MotionAware`). The perception only, never ground truth."""
