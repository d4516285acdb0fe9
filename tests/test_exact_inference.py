"""RL inference is platform-independent: stored observations give the stored actions bit
for bit (the file was made on the development machine; CI runs it on another), the
fixed-point network is order-independent, and it stays within 1e-3 of the float32 one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from agents.controller import DDPGController, EDDPGController
from agents.exact import ExactMLP

DATA = Path(__file__).resolve().parent / "data" / "exact_actions.npz"


@pytest.mark.parametrize("cls", [DDPGController, EDDPGController])
def test_stored_observations_give_stored_actions_bit_for_bit(cls):
    with np.load(DATA, allow_pickle=False) as z:
        for i, actor in enumerate(cls().actors):
            obs = z["obs17"] if actor.frame_stack == 1 else z["obs34"]
            got = np.array([actor(x) for x in obs])
            want = z[f"{cls.agent}_seed{i}"]
            assert np.array_equal(got, want), (
                f"{cls.agent} seed{i}: {int((got != want).any(axis=1).sum())} of {len(obs)} "
                "actions differ (after a retraining: python tests/make_exact_actions.py)")
            assert np.abs(got - np.array([actor.float32(x) for x in obs])).max() < 1e-3


def test_fixed_point_sums_do_not_depend_on_their_order():
    rng = np.random.default_rng(0)
    w1, b1 = rng.normal(0, 0.5, (64, 30)), rng.normal(0, 0.1, 64)
    w2, b2 = rng.normal(0, 0.5, (2, 64)), rng.normal(0, 0.1, 2)
    x = rng.uniform(-1, 1, 30)
    perm, hid = rng.permutation(30), rng.permutation(64)
    a = ExactMLP([(w1, b1), (w2, b2)])(x)
    b = ExactMLP([(w1[hid][:, perm], b1[hid]), (w2[:, hid], b2)])(x[perm])
    assert np.array_equal(a, b)
