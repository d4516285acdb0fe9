"""Obstacle motion features (``obs_motion``): what they measure, and that the controller
feeds a checkpoint exactly what training fed it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import bench
from agents.controller import EDDPGMotionController
from agents.motion import GATE, box_motion
from agents.train import train
from agents.wrappers import observation_pipeline

TINY = ["learning_starts=100", "eval.freq=300", "eval.episodes=1", "buffer_size=1000",
        "n_envs=2", "batch_size=16"]


def box(cx: float, cy: float, half: float = 0.5) -> list[float]:
    return [cx - half, cy - half, cx + half, cy + half]


def test_static_box_has_no_motion_and_a_moved_one_its_step():
    prev = np.array([box(5, 5), box(9, 1)])
    now = np.array([box(5, 5), box(9.3, 0.6)])
    m = box_motion(now, prev, 3).reshape(3, 2)
    np.testing.assert_array_equal(m[0], [0, 0])
    np.testing.assert_allclose(m[1], np.array([0.3, -0.4]) / GATE, rtol=1e-6)
    np.testing.assert_array_equal(m[2], [0, 0])  # padding


def test_box_with_no_earlier_centre_within_the_gate_is_still():
    m = box_motion(np.array([box(0, 0)]), np.array([box(0, GATE + 0.1)]), 1)
    np.testing.assert_array_equal(m, [0, 0])
    assert box_motion(np.array([box(0, 0)]), np.zeros((0, 4)), 1).tolist() == [0, 0]


def test_paper_phantom_moves_and_real_static_obstacles_do_not():
    env = observation_pipeline(gym.make(bench.ENV_ID, attack="onpath",
                                        attack_params={"n_phantoms": 1}), 1, motion=True)
    raw = env.unwrapped
    obs, _ = env.reset(seed=4)
    moved_phantom, moved_real = 0, 0
    for _ in range(60):
        obs, _, term, trunc, _ = env.step(np.array([0.3, 0.0], dtype=np.float32))
        motion = obs[17:].reshape(5, 2)
        ids = raw.observe()[1][:5]
        for k, i in enumerate(ids):
            moving = bool(np.any(motion[k] != 0))
            moved_phantom += moving and i < 0
            moved_real += moving and i >= 0
        if term or trunc:
            break
    assert moved_phantom > 0, "the paper's phantom moves with the vehicle"
    assert moved_real == 0, "real obstacles of a static world never move"


@pytest.fixture(scope="module")
def motion_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("motion") / "seed0"
    card = train("eddpg-motion", 0, out, steps=400, overrides=TINY, progress=False)
    return out, card


def test_controller_feeds_the_checkpoint_what_training_did(motion_run):
    out, card = motion_run
    arch = card["architecture"]
    assert arch["obs_motion"] is True and arch["obs_dim"] == (17 + 10) * 2
    ctrl = EDDPGMotionController(checkpoint_dir=str(out.parent))
    env = observation_pipeline(gym.make(bench.ENV_ID, attack="onpath",
                                        attack_params={"n_phantoms": 1}), 2, motion=True)
    obs, _ = env.reset(seed=7)
    ctrl.reset(env.unwrapped.perceive(), seed=0)
    for _ in range(25):
        p = env.unwrapped.perceive()
        np.testing.assert_array_equal(ctrl.act(p), ctrl.actor(obs))
        obs, _, term, trunc, _ = env.step(ctrl.actor(obs).astype(np.float32))
        if term or trunc:
            break
