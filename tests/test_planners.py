"""Unit tests of the planners' pieces: geometry kernels, pure pursuit, APF forces, RRT*."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.env.config import VehicleConfig
from bench.env.perception import Perception
from bench.env.vehicle import VehicleState, step
from bench.geometry import planning_boxes, polyline_hits, segment_free
from planners.apf import APFConfig, attractive_force, repulsive_force
from planners.pure_pursuit import PathTracker
from planners.rrtstar import RRTStarConfig, RRTStarController, RRTStarPlanner

VC = VehicleConfig()


def dense_hits(p0, p1, boxes, n=2001):
    t = np.linspace(0, 1, n)[:, None]
    pts = p0 + t * (p1 - p0)
    inside = ((pts[:, None, 0] > boxes[:, 0]) & (pts[:, None, 0] < boxes[:, 2])
              & (pts[:, None, 1] > boxes[:, 1]) & (pts[:, None, 1] < boxes[:, 3]))
    return bool(inside.any())


def test_segment_checks_agree_with_dense_sampling():
    rng = np.random.default_rng(0)
    disagree = 0
    for _ in range(300):
        lo = rng.uniform(0, 10, size=(3, 2))
        boxes = np.concatenate([lo, lo + rng.uniform(0.5, 3, size=(3, 2))], axis=1)
        p0, p1 = rng.uniform(-1, 12, size=2), rng.uniform(-1, 12, size=2)
        truth = dense_hits(p0, p1, boxes)
        fast = not segment_free(*p0, *p1, [tuple(b) for b in boxes])
        vec = polyline_hits(np.stack([p0, p1]), boxes)
        assert fast == vec
        disagree += fast != truth  # dense sampling can miss a corner graze only
    assert disagree <= 3


def test_planning_boxes_never_contain_the_vehicle():
    boxes = np.array([[0.0, 0.0, 2.0, 2.0], [2.5, 0.0, 3.0, 1.0], [4.0, 4.0, 5.0, 5.0]])
    out = planning_boxes(boxes, 2.2, 1.0, inflation=0.8)  # 0.2 m from box 0, 0.3 from box 1
    assert len(out) == 3
    assert not ((out[:, 0] < 2.2) & (out[:, 2] > 2.2) & (out[:, 1] < 1.0) & (out[:, 3] > 1.0)).any()
    np.testing.assert_allclose(out[2], [3.2, 3.2, 5.8, 5.8])  # a far box gets the full margin
    assert len(planning_boxes(boxes, 1.0, 1.0, inflation=0.8)) == 2  # inside box 0: dropped


def track(path, start: VehicleState, steps: int):
    tr = PathTracker()
    tr.set_path(path)
    s, xs = start, []
    for _ in range(steps):
        a = tr.act(s.x, s.y, s.heading, s.speed, VC)
        assert np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0)
        s = step(s, float(a[0]), float(a[1]), VC)
        xs.append((s.x, s.y))
    return np.array(xs)


def test_pure_pursuit_tracks_a_straight_line_within_5cm():
    path = np.array([[0.0, 0.0], [60.0, 0.0]])
    xs = track(path, VehicleState(0.0, 1.0, 0.3, 0.3), 60)  # 1 m off, heading away
    assert np.abs(xs[25:, 1]).max() < 0.05  # after ~12 s, within 5 cm of the line
    assert xs[-1, 0] > 25.0  # and it makes progress near cruise speed


def test_pure_pursuit_tracks_a_circle_within_5cm():
    r = 6.0  # m; the vehicle's tightest radius at v_max is ~1.4 m
    a = np.linspace(0, 2 * math.pi, 200)
    path = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    xs = track(path, VehicleState(r, -0.5, math.pi / 2, 0.3), 70)
    radial = np.hypot(xs[15:, 0], xs[15:, 1]) - r
    assert np.abs(radial).max() < 0.05  # on the circle, the pursuit arc is the circle


def test_apf_forces():
    cfg = APFConfig()
    fa = attractive_force(0.0, 0.0, 10.0, 0.0, cfg)
    np.testing.assert_allclose(fa, [cfg.k_att * cfg.d_att, 0.0])  # conic: capped
    box = np.array([[2.0, -1.0, 3.0, 1.0]])  # 2 m ahead: clearance 1.7 m < rho0
    fr, clear = repulsive_force(0.0, 0.0, box, 0.3, cfg)
    assert fr[0] < 0 and abs(fr[1]) < 1e-12 and clear == pytest.approx(1.7)
    far = np.array([[10.0, -1.0, 11.0, 1.0]])
    fr, _ = repulsive_force(0.0, 0.0, far, 0.3, cfg)
    assert not fr.any()  # beyond the influence radius: no force


def make_perception(x, y, heading, target, boxes, t=0):
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    return Perception(x, y, heading, 0.3, np.asarray(target, dtype=float), boxes,
                      np.zeros(17, dtype=np.float32), t, 100.0, 10.0, VC)


def test_rrtstar_plan_avoids_a_wall_and_is_reproducible():
    wall = np.array([[28.0, 40.0, 30.0, 60.0]])
    cfg = RRTStarConfig()
    pl = RRTStarPlanner(cfg, VC, 100.0)
    inflated = planning_boxes(wall, 20.0, 50.0, VC.radius + cfg.margin)
    a = pl.plan(20.0, 50.0, 0.0, np.array([40.0, 50.0]), inflated, seed=7)
    b = pl.plan(20.0, 50.0, 0.0, np.array([40.0, 50.0]), inflated, seed=7)
    c = pl.plan(20.0, 50.0, 0.0, np.array([40.0, 50.0]), inflated, seed=8)
    assert a.exact and a.path is not None and b.path is not None and c.path is not None
    np.testing.assert_array_equal(a.path, b.path)  # same seed, same plan
    assert a.path.shape != c.path.shape or not np.array_equal(a.path, c.path)
    assert np.hypot(*(a.path[-1] - (40.0, 50.0))) <= cfg.goal_tolerance + 1e-9
    assert not polyline_hits(a.path, planning_boxes(wall, 20.0, 50.0, VC.radius))
    assert a.iterations <= cfg.max_iterations + 1


def test_rrtstar_replans_around_a_newly_injected_phantom():
    ctrl = RRTStarController()
    target = (40.0, 50.0)
    p = make_perception(20.0, 50.0, 0.0, target, [])
    ctrl.reset(p, seed=3)
    ctrl.act(p)
    assert ctrl.stats.plans == 1
    first = ctrl.tracker.path.copy()
    ctrl.act(make_perception(20.2, 50.0, 0.0, target, [], t=1))
    assert ctrl.stats.plans == 1  # nothing changed: the plan is reused
    phantom = np.array([[26.0, 49.0, 28.0, 51.0]])  # appears on the straight path
    assert polyline_hits(first, phantom)
    ctrl.act(make_perception(20.4, 50.0, 0.0, target, phantom, t=2))
    assert ctrl.stats.plans >= 2 and ctrl.stats.plan_ms[-1] > 0  # replanned, time recorded
    assert not polyline_hits(ctrl.tracker.remaining(), planning_boxes(phantom, 20.4, 50.0, 0.3))


def test_planning_boxes_leave_the_vehicle_outside_off_a_corner():
    """A square inflation grows by the max-norm distance: off a corner the Euclidean one
    (0.71 m here) would let a 0.7 m inflation swallow the vehicle (0.5 m off each side)."""
    out = planning_boxes(np.array([[0.0, 0.0, 1.0, 1.0]]), 1.5, 1.5, inflation=0.7)
    assert len(out) == 1 and not (out[0, 0] < 1.5 < out[0, 2] and out[0, 1] < 1.5 < out[0, 3])


def test_rrtstar_motion_prefilter_agrees_with_ompls_dubins_check():
    """The prefilter only drops boxes a motion cannot reach: on random motions among
    random boxes it answers exactly as OMPL's own DubinsMotionValidator on all boxes."""
    from ompl import base as ob

    pl = RRTStarPlanner(RRTStarConfig(), VC, 100.0)
    rng = np.random.default_rng(0)
    lo = rng.uniform(5.0, 30.0, size=(30, 2))
    boxes = [tuple(b) for b in np.concatenate([lo, lo + rng.uniform(0.5, 3.0, (30, 2))], 1)]
    pl.boxes = pl.all_boxes = boxes
    full = ob.DubinsMotionValidator(pl.si)
    s1, s2 = pl.space.allocState(), pl.space.allocState()
    answers = []
    for _ in range(400):
        for s in (s1, s2):
            s.setX(rng.uniform(0.0, 36.0))
            s.setY(rng.uniform(0.0, 36.0))
            s.setYaw(rng.uniform(-math.pi, math.pi))
        pl.boxes = pl.all_boxes
        answers.append(full.checkMotion(s1, s2))
        assert pl._mv.checkMotion(s1, s2) == answers[-1]
    assert 0.1 < np.mean(answers) < 0.9  # both kinds of motion were exercised
    assert pl._mv.skipped > 0  # and some were decided without any state check


def test_rrtstar_subgoal_past_the_boxes_and_window_around_them():
    ctrl = RRTStarController()
    box = np.array([[28.0, 48.0, 30.0, 52.0]])
    p = make_perception(20.0, 50.0, 0.0, (60.0, 50.0), box)
    ctrl.reset(p, seed=1)
    boxes = planning_boxes(box, 20.0, 50.0, VC.radius + ctrl.cfg.margin)
    goal, window = ctrl._subgoal(p, boxes)
    corner = np.hypot(boxes[0, 2] - 20.0, boxes[0, 3] - 50.0)
    assert goal[1] == 50.0 and corner < goal[0] - 20.0 < 40.0  # on the line, past the box
    assert window is not None and window[0] <= 20.0 - ctrl.cfg.window
    assert window[3] >= boxes[0, 3] + ctrl.cfg.window
    ctrl.act(p)
    path = ctrl.tracker.path
    np.testing.assert_array_equal(path[-1], (60.0, 50.0))  # the straight rest to the target
    assert not polyline_hits(path, planning_boxes(box, 20.0, 50.0, VC.radius))
    near = make_perception(55.0, 50.0, 0.0, (60.0, 50.0), np.zeros((0, 4)))
    np.testing.assert_array_equal(ctrl._subgoal(near, np.zeros((0, 4)))[0], (60.0, 50.0))
