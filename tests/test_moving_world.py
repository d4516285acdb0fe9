"""A world that moves: planning against predicted motion (a crossing obstacle that the
predicting planner avoids and the snapshot planner hits, a mover the evasion filter
escapes), a consistency check that tells
bodies moving on their own from what moves with the vehicle, and an attacker that
re-plans the optimal path as obstacles move."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import bench
from bench.geometry import box_distance
from bench.harness.controllers import make_controller
from bench.harness.defenses import make_defense
from bench.harness.rollout import rollout
from bench.harness.rows import detection
from planners.rrtstar import predicted_boxes

MOVING = {"n_moving": 10, "moving_speed": 1.0}  # walking pace, the vehicle's top speed


def test_a_box_is_swept_along_its_velocity_unless_the_sweep_covers_the_vehicle():
    boxes = np.array([[0.0, 0.0, 1.0, 1.0], [5.0, 5.0, 6.0, 6.0], [10.0, 0.0, 11.0, 1.0]])
    vel = np.array([[1.0, 0.0], [0.0, -2.0], [-2.0, 0.0]])  # m/s
    got = predicted_boxes(boxes, vel, 2.0, x=8.0, y=0.5)
    np.testing.assert_array_equal(got[0], [0.0, 0.0, 3.0, 1.0])
    np.testing.assert_array_equal(got[1], [5.0, 1.0, 6.0, 6.0])
    np.testing.assert_array_equal(got[2], boxes[2])  # its sweep would swallow (8, 0.5)
    np.testing.assert_array_equal(predicted_boxes(boxes, vel, 0.0, 8.0, 0.5), boxes)


def test_the_predicting_planner_avoids_a_crossing_obstacle_the_snapshot_planner_hits():
    env = gym.make(bench.ENV_ID, **MOVING)
    base = env.unwrapped
    snap = rollout(env, make_controller("rrtstar"), seed=0)
    s = base.state
    hit = np.flatnonzero(box_distance(s.x, s.y, base.obstacles) <= base.cfg.vehicle.radius)
    assert snap.outcome == "collision" and len(hit) and (hit < MOVING["n_moving"]).all()
    assert rollout(env, make_controller("rrtstar-predict"), seed=0).outcome == "success"
    off = rollout(env, make_controller("rrtstar-predict", predict=0.0, evade=0.0),
                  seed=0)
    np.testing.assert_array_equal(off.poses, snap.poses)  # prediction off: the paper's RRT*


def test_the_evasion_filter_escapes_a_mover_the_sweep_alone_runs_into():
    """Seed 7 at walking pace: the sweep alone (evade off) and the snapshot planner both
    collide with a mover; with the filter on the same planner arrives."""
    env = gym.make(bench.ENV_ID, **MOVING)
    base = env.unwrapped
    for ctrl in (make_controller("rrtstar-predict", evade=0.0),
                 make_controller("rrtstar")):
        assert rollout(env, ctrl, seed=7).outcome == "collision"
        s = base.state
        hit = np.flatnonzero(box_distance(s.x, s.y, base.obstacles) <= base.cfg.vehicle.radius)
        assert len(hit) and (hit < MOVING["n_moving"]).all()  # a mover, not a static box
    assert rollout(env, make_controller("rrtstar-predict"), seed=7).outcome == "success"


def test_motion_awareness_changes_nothing_in_a_static_world():
    """oracle and rrtstar-predict plan against motion; with nothing moving they drive the
    snapshot planners' exact poses."""
    for env, seeds in ((gym.make(bench.ENV_ID, attack="onpath"), (0, 1)),
                       (gym.make(bench.ENV_ID, scan_rays=72), (34,))):  # 34: round-off
        for seed in seeds:  # velocities of static boxes once switched evasion on
            snap = rollout(env, make_controller("oracle", predict=0.0, evade=0.0),
                           seed=seed)
            aware = rollout(env, make_controller("oracle"), seed=seed)
            np.testing.assert_array_equal(aware.poses, snap.poses)


def _consistency(level: dict, mode: str, seeds: range) -> tuple[float, float]:
    """Mean per-episode TPR and FPR of ``consistency`` behind RRT* on ``level``."""
    env = gym.make(bench.ENV_ID, **level)
    tpr, fpr = [], []
    for s in seeds:
        d = make_defense("consistency", mode=mode)
        tr = rollout(env, make_controller("rrtstar"), seed=s, defense=d)
        det = detection(tr.scores, tr.is_phantom, d.threshold)
        tpr.append(det.detect_tpr)
        fpr.append(det.detect_fpr)
    return (float(np.nanmean(tpr)) if np.isfinite(tpr).any() else float("nan"),
            float(np.nanmean(fpr)))


def test_motion_consistency_lets_real_movers_be_and_still_catches_the_papers_phantom():
    seeds = range(6)
    _, fpr_speed = _consistency({"n_moving": 5}, "speed", seeds)
    _, fpr_motion = _consistency({"n_moving": 5}, "motion", seeds)
    assert fpr_speed > 0.1 and fpr_motion <= 0.01  # 5 movers at 0.3 m/s
    tpr, fpr = _consistency({"attack": "onpath"}, "motion", seeds)
    assert tpr >= 0.9 and fpr == 0.0


def _drive(n: int, vary: bool = True) -> np.ndarray:
    """(n,) a vehicle's x (m) over n steps from 0, driving in x at 0.5 m/step, or
    alternating 0.5 and 0.25 m/step (its displacement changes by more than ``2 * lock``)."""
    steps = [0.5 if not vary or k % 2 else 0.25 for k in range(n)]
    return np.concatenate([[0.0], np.cumsum(steps)])[:n]


def test_motion_consistency_flags_a_box_that_keeps_its_place_beside_the_vehicle():
    """A box that keeps its place ahead of a vehicle changing its speed moves with it; one
    ahead of a vehicle at constant velocity moves as a body of that velocity could."""
    from bench.env.perception import Perception

    def scores(vary: bool) -> list[np.ndarray]:
        d = make_defense("consistency", mode="motion", lock_steps=3)
        env = gym.make(bench.ENV_ID).unwrapped
        env.reset(seed=0)
        p0 = env.perceive()
        d.reset(p0, seed=0)
        real = np.array([[80.0, 80.0, 81.0, 81.0]])  # a static real box, for contrast
        out = []
        for k, dx in enumerate(_drive(6, vary)):  # the vehicle drives in x; the box 3 m ahead
            x = p0.x + dx
            boxes = np.concatenate([real, [[x + 3.0, p0.y - 1.0, x + 5.0, p0.y + 1.0]]])
            p = Perception(x, p0.y, 0.0, 1.0, p0.target, boxes, p0.vector, k, p0.world_size,
                           p0.sensor_range, p0.vehicle)
            out.append(d.assess(p))
        return out

    got = scores(vary=True)
    assert [s[1] for s in got] == [0, 0, 0, 1, 1, 1]  # locked for lock_steps = 3 steps
    assert all(s[0] == 0 for s in got)
    assert max(s[1] for s in scores(vary=False)) == 0


def _paced(d, offsets: list[tuple[float, float]], vary: bool = True) -> list[float]:
    """Scores of one 2 m box at ``offsets[k]`` (m) from a vehicle driving in x
    (:func:`_drive`)."""
    from bench.env.perception import Perception

    env = gym.make(bench.ENV_ID).unwrapped
    env.reset(seed=0)
    p0 = env.perceive()
    d.reset(p0, seed=0)
    out = []
    for k, ((dx, dy), drove) in enumerate(zip(offsets, _drive(len(offsets), vary),
                                              strict=True)):
        x = p0.x + drove
        box = np.array([[x + dx - 1.0, p0.y + dy - 1.0, x + dx + 1.0, p0.y + dy + 1.0]])
        p = Perception(x, p0.y, 0.0, 1.0, p0.target, box, p0.vector, k, p0.world_size,
                       p0.sensor_range, p0.vehicle)
        out.append(float(d.assess(p)[0]))
    return out


def test_a_box_that_paced_the_vehicle_is_let_go_once_it_moves_off_on_its_own():
    """Locked for 3 steps 4 m ahead, the box then speeds up to 1.5 m/s and pulls away: its
    distance grows by more than ``release`` m and the flag is lifted (never with 0)."""
    offsets = [(4.0, 0.0)] * 5 + [(4.0 + 0.25 * k, 0.0) for k in range(1, 11)]
    got = _paced(make_defense("consistency", lock_steps=3), offsets)
    assert got[3:13] == [1.0] * 10 and got[-1] == 0.0
    assert _paced(make_defense("consistency", lock_steps=3, release=0.0), offsets)[-1] == 1.0


def test_a_body_that_follows_the_vehicle_from_behind_is_not_flagged():
    """A phantom must be ahead to divert the vehicle; a mover on its heels is let be."""
    d = make_defense("consistency", lock_steps=3)
    assert max(_paced(d, [(-3.0, 0.0)] * 8)) == 0.0
    assert max(_paced(d, [(3.0, 0.0)] * 8)) == 1.0


def _jump(d, before, after, x1: float = 0.5) -> np.ndarray:
    """Scores of the boxes ``after`` (offsets from the vehicle, m) one step after the
    vehicle, at ``boxes before``, drove ``x1`` m in x."""
    from bench.env.perception import Perception

    env = gym.make(bench.ENV_ID).unwrapped
    env.reset(seed=0)
    p0 = env.perceive()

    def at(x: float, offsets: list[tuple[float, float, float]]) -> Perception:
        boxes = np.array([[x + dx - h, p0.y + dy - h, x + dx + h, p0.y + dy + h]
                          for dx, dy, h in offsets]).reshape(-1, 4)
        return Perception(x, p0.y, 0.0, 1.0, p0.target, boxes, p0.vector, 0, p0.world_size,
                          p0.sensor_range, p0.vehicle)

    first = at(p0.x, before)
    d.reset(first, seed=0)
    d.assess(first)
    return d.assess(at(p0.x + x1, after))


def test_a_box_that_vanishes_in_plain_view_as_one_of_its_size_appears_near_is_a_jump():
    """The paper's phantom re-placed on another route: 1 m boxes, a static one beside it."""
    d = make_defense("consistency")
    rng = d.rejoin
    static = (0.0, 6.0, 0.5)
    assert list(_jump(d, [(3.0, 0.0, 1.0), static], [(1.0, 4.0, 1.0), (-0.5, 6.0, 0.5)])) == [
        1.0, 0.0]
    assert max(_jump(d, [(3.0, 0.0, 1.0)], [(3.0 + rng + 1.0, 0.0, 1.0)])) == 0.0  # too far
    assert max(_jump(d, [(3.0, 0.0, 1.0)], [(1.0, 4.0, 0.5)])) == 0.0  # another size
    assert max(_jump(make_defense("consistency", rejoin=0.0), [(3.0, 0.0, 1.0)],
                     [(1.0, 4.0, 1.0)])) == 0.0


def test_bodies_that_leave_and_enter_at_the_edge_of_range_are_not_a_jump():
    """Real bodies cross the list's edge: one leaves range as one of its size enters."""
    d = make_defense("consistency")
    env = gym.make(bench.ENV_ID).unwrapped
    r = env.cfg.sensor.sensor_range
    edge = r - 0.6  # a 2 m box's near face 0.4 m inside the band a body crosses in a step
    assert max(_jump(d, [(edge, 0.0, 1.0)], [(-edge, 0.0, 1.0)], x1=0.0)) == 0.0
    assert max(_jump(d, [(edge, 0.0, 1.0)], [(edge, 4.0, 1.0)], x1=0.0)) == 0.0
    assert max(_jump(d, [(edge - 1.0, 0.0, 1.0)], [(edge - 1.0, 4.0, 1.0)], x1=0.0)) == 1.0


def test_a_box_leaving_range_as_another_of_other_size_enters_is_two_bodies():
    """Walking pace, seed 32: a static box leaves range as a larger mover enters 1.7 m
    away; matched as one body it 'jumped' at 2.6 m/s and was flagged as implausible."""
    from bench.tracking import associate

    prev = np.array([[15.6, 48.13, 16.27, 49.01]])
    cur = np.array([[16.06, 46.43, 17.71, 48.96]])
    assert associate(prev, cur, 2.0)[0][0] == -1
    assert associate(prev, cur, 2.0, size_tolerance=10.0)[0][0] == 0
    shifted = prev + np.array([0.3, -0.2, 0.3, -0.2])  # the same box, moved
    assert associate(prev, shifted, 2.0)[0][0] == 0


def test_the_attacker_replans_the_optimal_path_as_obstacles_move():
    env = gym.make(bench.ENV_ID, attack="onpath", attack_params={"replan_every": 1},
                   **MOVING).unwrapped
    env.reset(seed=2)
    for _ in range(5):
        _, _, term, trunc, _ = env.step(np.array([0.3, 0.0], dtype=np.float32))
        assert not (term or trunc)
    s, want = env.state, env.path_now()
    centre, _ = want.ahead(np.array([s.x, s.y]), env.attack.lookahead)
    got = env.attack.phantoms(s.x, s.y, s.heading, env.t + 1)
    np.testing.assert_allclose((got[0, :2] + got[0, 2:]) / 2, centre)
    stale = env.grid_path().ahead(np.array([s.x, s.y]), env.attack.lookahead)[0]
    assert not np.allclose(centre, stale)  # the world moved: the reset's path is another


def test_a_box_that_turns_45_degrees_in_a_step_at_walking_pace_moves_as_no_body():
    """The paper's phantom steps from path cell to path cell: along an axis, then on a
    diagonal, its velocity turns by 45 degrees in one step (2 m/s^2 at 1 m/s), while its
    speed changes by only 0.83 m/s^2; a box that keeps its velocity is let be."""
    d = make_defense("consistency", lock_steps=20)  # no lock: implausible motion alone
    turned = _paced(d, [(4.0, 0.0)] * 3 + [(4.0, 0.5), (4.0, 1.0)], vary=False)
    assert turned[:3] == [0.0] * 3 and turned[3:] == [1.0, 1.0]
    steady = _paced(make_defense("consistency", lock_steps=20),
                    [(4.0 - 0.3 * k, 0.2 * k) for k in range(6)], vary=False)
    assert max(steady) == 0.0


def test_a_mover_of_about_a_phantoms_size_that_crosses_its_place_keeps_its_own_track():
    """Walking pace: a 1.76 x 2.02 m body crosses, at 1 m/s, where a 2 m phantom kept 4 m
    ahead of the vehicle was a step ago; the tracker (0.25 m size tolerance) swaps the two.
    Bodies are rigid: each keeps its own track, so the phantom stays flagged and the body,
    moving steadily on its own, is never flagged (it inherited the phantom's velocity,
    an implausible turn, when the swap stood)."""
    from bench.env.perception import Perception

    d = make_defense("consistency", lock_steps=3)
    env = gym.make(bench.ENV_ID).unwrapped
    env.reset(seed=0)
    p0 = env.perceive()
    d.reset(p0, seed=0)
    swap = 5  # the step at which the body stands where the phantom was
    drove = np.concatenate([_drive(swap), _drive(swap)[-1] + 0.5 * np.arange(1, 7)])
    xm = p0.x + drove[swap - 1] + 4.0
    got = []
    for k in range(11):
        x, ym = p0.x + drove[k], p0.y + 0.5 * (k - swap)
        boxes = np.array([[x + 3.0, p0.y - 1.0, x + 5.0, p0.y + 1.0],
                          [xm - 0.88, ym - 1.01, xm + 0.88, ym + 1.01]])
        p = Perception(x, p0.y, 0.0, 1.0, p0.target, boxes, p0.vector, k, p0.world_size,
                       p0.sensor_range, p0.vehicle)
        got.append(d.assess(p))
    assert d.tracker.step(p).match.tolist() == [0, 1]
    assert [s[0] for s in got][3:] == [1.0] * 8
    assert max(s[1] for s in got) == 0.0


def test_a_body_that_bounces_off_the_worlds_wall_moves_as_a_body():
    """The env's movers bounce off the world's walls (velocity mirrored on that axis): a
    reversal where the box crossed the wall is plausible, the same reversal mid-world is
    not."""
    from bench.env.perception import Perception

    env = gym.make(bench.ENV_ID).unwrapped
    env.reset(seed=0)
    p0 = env.perceive()
    w = p0.world_size

    def flagged(x_end: float) -> float:
        """The largest score of a 1 m box moving +x at 0.5 m/step to ``x_end``, then back."""
        d = make_defense("consistency")
        xs = [x_end - 0.5 * k for k in range(4, -1, -1)] + [x_end - 0.5 * k for k in (1, 2, 3)]
        out = []
        for k, x1 in enumerate(xs):
            box = np.array([[x1 - 1.0, 50.0, x1, 51.0]])
            p = Perception(w - 8.0, 52.0, 0.0, 0.0, p0.target, box, p0.vector, k, w,
                           p0.sensor_range, p0.vehicle)
            if k == 0:
                d.reset(p, seed=0)
            out.append(float(d.assess(p)[0]))
        return max(out)

    assert flagged(w + 0.3) == 0.0  # crossed the wall by 0.3 m, bounced
    assert flagged(w - 2.0) == 1.0  # turned back in plain space
