"""The field's per-episode metrics against hand computations on fixed trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.env.config import VehicleConfig
from bench.harness.navmetrics import (
    barn_score,
    clearances,
    mean_curvature,
    nav_metrics,
    speed_jerk,
    steer_jerk,
    struck,
)
from planners.evasion import evade, first_violation

VC = VehicleConfig()  # dt 0.5 s, v_max 1 m/s, radius 0.3 m
# Four poses (x, y, heading, speed): a straight metre, then a quarter turn.
POSES = np.array([[0.0, 0.0, 0.0, 0.3], [0.5, 0.0, 0.0, 0.5], [1.0, 0.0, 0.0, 1.0],
                  [1.0, 1.0, math.pi / 2, 0.8]])
BOX = [np.array([[2.0, -1.0, 3.0, 1.0]])]  # one static box, 1 m ahead of the third pose


def test_clearance_is_the_distance_to_the_nearest_box_less_the_radius():
    np.testing.assert_allclose(clearances(POSES, BOX, 0.3), [1.7, 1.2, 0.7, 0.7])


def test_speed_jerk_is_the_mean_second_difference_over_dt_squared():
    # speeds 0.3, 0.5, 1.0, 0.8: second differences 0.3 and -0.7 -> mean |.| 0.5 / 0.25
    assert speed_jerk(POSES[:, 3], 0.5) == pytest.approx(2.0)
    assert math.isnan(speed_jerk(np.array([0.3, 0.4]), 0.5))


def test_steer_jerk_is_the_yaw_rates_second_difference_over_dt_squared():
    # yaw rates 0, 0, pi: one second difference pi -> pi / 0.25 (rad/s^3)
    assert steer_jerk(POSES[:, 2], 0.5) == pytest.approx(math.pi / 0.25)
    # a wrap across +-pi is a small turn, not a full one: yaw rates w, 0, 0 with
    # w = (2 pi - 6.2) / 0.5, one second difference w
    assert steer_jerk(np.array([3.1, -3.1, -3.1, -3.1]), 0.5) == pytest.approx(
        (2 * math.pi - 6.2) / 0.5 / 0.25, rel=1e-9)


def test_mean_curvature_is_total_turn_over_length():
    assert mean_curvature(POSES) == pytest.approx((math.pi / 2) / 2.0)


def test_barn_score_clips_the_time_at_two_and_eight_optimal_times():
    # OT = 10 m / 1 m/s = 10 s
    assert barn_score(True, 10.0, 30, VC) == pytest.approx(10 / 20)  # 15 s -> clipped to 20
    assert barn_score(True, 10.0, 60, VC) == pytest.approx(10 / 30)
    assert barn_score(True, 10.0, 400, VC) == pytest.approx(10 / 80)  # 200 s -> 80
    assert barn_score(False, 10.0, 60, VC) == 0.0
    assert math.isnan(barn_score(True, math.inf, 60, VC))


def test_unsafe_share_counts_the_driven_steps_within_the_safety_distance():
    m = nav_metrics(POSES, BOX, "success", 2.0, VC, safety_distance=1.0)
    assert m.unsafe_share == pytest.approx(2 / 3)  # clearances 1.2, 0.7, 0.7
    assert nav_metrics(POSES, BOX, "success", 2.0, VC, safety_distance=0.5).unsafe_share == 0.0
    assert m.struck_collision is False


def test_a_collision_is_struck_when_the_box_closed_the_gap_faster_than_the_vehicle():
    poses = np.array([[0.0, 0.0, 0.0, 0.3], [0.15, 0.0, 0.0, 0.3]])
    coming = [np.array([[1.0, -1.0, 2.0, 1.0]]), np.array([[0.4, -1.0, 1.4, 1.0]])]
    assert struck(poses, coming, 0.5)  # the box moved 0.6 m toward, the vehicle 0.15 m
    waiting = [np.array([[0.4, -1.0, 1.4, 1.0]])] * 2
    assert not struck(poses, waiting, 0.5)
    assert not struck(poses, waiting[:1], 0.5)  # a static world
    assert nav_metrics(poses, coming, "collision", 1.0, VC).struck_collision is True


def test_the_filter_passes_a_safe_command_and_escapes_a_mover_on_collision_course():
    pose = (0.0, 0.0, 0.0, 1.0, 0.0)  # at the origin, heading +x at 1 m/s
    ahead = np.array([[6.0, -0.5, 7.0, 0.5]])  # 6 m ahead, coming at 1 m/s
    straight = np.array([0.0, 0.0])
    assert first_violation(pose, straight[None], ahead, np.array([[-1.0, 0.0]]), 8, 0.4,
                           VC)[0] <= 8
    got = evade(pose, straight, ahead, np.array([[-1.0, 0.0]]), 4.0, 0.4, VC)
    assert not np.array_equal(got, straight)
    assert first_violation(pose, got[None], ahead, np.array([[-1.0, 0.0]]), 8, 0.4, VC)[0] > 8
    # the same box moving away: the command passes unchanged
    np.testing.assert_array_equal(
        evade(pose, straight, ahead, np.array([[1.0, 0.0]]), 4.0, 0.4, VC), straight)
    # nothing moves: the filter does not look
    np.testing.assert_array_equal(evade(pose, straight, ahead, np.zeros((1, 2)), 4.0, 0.4,
                                        VC), straight)
