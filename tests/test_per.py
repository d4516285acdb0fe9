"""Prioritized replay: proportional sampling, IS weights, priority updates, wrap-around."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from agents.eddpg import weighted_td_loss
from agents.per import PrioritizedReplayBuffer, SumTree

OBS = spaces.Box(-1, 1, (3,), dtype=np.float32)
ACT = spaces.Box(-1, 1, (2,), dtype=np.float32)


def filled(n: int, capacity: int = 64, **kw) -> PrioritizedReplayBuffer:
    buf = PrioritizedReplayBuffer(capacity, OBS, ACT, device="cpu", seed=0, **kw)
    for i in range(n):
        o = np.full((1, 3), i, dtype=np.float32)
        buf.add(o, o, np.zeros((1, 2)), np.array([float(i)]), np.array([False]), [{}])
    return buf


def test_sum_tree_sums_and_find():
    t = SumTree(5)
    t.update(np.arange(5), np.array([1.0, 2.0, 3.0, 4.0, 0.0]))
    assert t.total == pytest.approx(10.0)
    np.testing.assert_array_equal(t.find(np.array([0.5, 1.5, 3.2, 9.9])), [0, 1, 2, 3])


def test_sampling_frequencies_proportional_to_priorities():
    buf = filled(4, capacity=4, alpha=1.0)
    buf.update_priorities(np.arange(4), np.array([1.0, 2.0, 3.0, 4.0]))
    counts = np.zeros(4)
    for _ in range(400):
        counts += np.bincount(buf.sample_prioritized(50).indices, minlength=4)
    freq = counts / counts.sum()
    expected = np.array([1, 2, 3, 4]) / 10
    # chi-square goodness of fit at a fixed seed (20,000 draws): well within 1 %
    np.testing.assert_allclose(freq, expected, atol=0.01)


def test_importance_sampling_weights():
    buf = filled(4, capacity=4, alpha=1.0, beta0=0.5, beta_steps=10**9)
    buf.update_priorities(np.arange(4), np.array([1.0, 2.0, 3.0, 4.0]))
    s = buf.sample_prioritized(64)
    p = np.array([1, 2, 3, 4])[s.indices] / 10
    w = (4 * p) ** -0.5
    np.testing.assert_allclose(s.weights.numpy().ravel(), w / w.max(), rtol=1e-5)


def test_beta_anneals_to_one():
    buf = filled(8, beta0=0.4, beta_steps=100)
    assert buf.beta == pytest.approx(0.4)
    for _ in range(4):
        buf.sample_prioritized(50)
    assert buf.beta == pytest.approx(1.0)


def test_priority_updates_change_sampling():
    buf = filled(8, capacity=8, alpha=1.0)
    buf.update_priorities(np.arange(8), np.full(8, 1e-3))
    buf.update_priorities(np.array([5]), np.array([100.0]))
    idx = buf.sample_prioritized(200).indices
    assert np.mean(idx == 5) > 0.9


def test_capacity_wrap_around():
    buf = filled(10, capacity=4)
    assert buf.full and buf.size() == 4
    s = buf.sample_prioritized(200).samples
    stored = set(s.rewards.numpy().ravel().tolist())
    assert stored <= {6.0, 7.0, 8.0, 9.0}  # the oldest six were overwritten
    assert len(stored) == 4


def test_weighted_td_loss_applies_weights():
    q = th.tensor([[1.0], [2.0], [4.0]])
    y = th.tensor([[0.0], [0.0], [0.0]])
    w = th.tensor([[1.0], [0.5], [0.0]])
    loss, td = weighted_td_loss(q, y, w)
    assert loss.item() == pytest.approx((1 * 1 + 0.5 * 4 + 0 * 16) / 3)
    np.testing.assert_allclose(td.numpy().ravel(), [1, 2, 4])
    plain, _ = weighted_td_loss(q, y, None)
    assert plain.item() == pytest.approx((1 + 4 + 16) / 3)


@pytest.mark.parametrize("algo", ["EDDPG", "ETD3"])
def test_eddpg_train_uses_weights_and_updates_priorities(algo):
    """Prioritized replay on the DDPG update and on TD3's (twin critics: the first
    critic's TD errors become the priorities)."""
    import gymnasium as gym

    import agents.eddpg
    import bench

    cls = getattr(agents.eddpg, algo)
    model = cls("MlpPolicy", gym.make(bench.ENV_ID), learning_starts=64, batch_size=32,
                  buffer_size=500, policy_kwargs={"net_arch": [16]}, seed=0, device="cpu")
    assert len(model.critic.q_networks) == (2 if algo == "ETD3" else 1)
    buf = model.replay_buffer
    assert isinstance(buf, PrioritizedReplayBuffer)
    seen = []
    original = buf.sample_prioritized

    def spy(*a, **kw):
        out = original(*a, **kw)
        seen.append(out.weights)
        return out

    buf.sample_prioritized = spy  # record what train() asked for
    model.learn(200)
    assert seen, "EDDPG.train() must draw prioritized batches"
    leaves = buf.tree.leaves()[: buf.size()]
    assert len(np.unique(np.round(leaves, 8))) > 10  # priorities now follow the TD errors
    no_per = cls("MlpPolicy", gym.make(bench.ENV_ID), per=False, seed=0, device="cpu")
    assert not isinstance(no_per.replay_buffer, PrioritizedReplayBuffer)


def test_memory_optimized_storage_is_refused_clearly():
    with pytest.raises(ValueError, match="optimize_memory_usage"):
        PrioritizedReplayBuffer(64, OBS, ACT, device="cpu", optimize_memory_usage=True)


@pytest.mark.parametrize(("td3", "n_step"), [(False, 1), (True, 1), (False, 3)])
def test_lean_update_gives_sb3_weights_bit_for_bit(td3, n_step):
    """LeanDDPG skips only work whose result SB3 throws away (agents/eddpg.py); LeanTD3,
    the same update with twin critics, target smoothing and the delayed actor, gives
    SB3's TD3 weights (its target noise drawn from torch's generator as SB3 draws it); with
    n-step returns both read each sample's discount from SB3's NStepReplayBuffer."""
    import torch as th

    from agents.config import load_config
    from agents.train import make_model, make_vec_env

    hp = load_config("ddpg", ["learning_starts=200", "n_envs=2", "buffer_size=2000",
                              "batch_size=32", "net_arch=[16,16]", f"td3={str(td3).lower()}",
                              f"n_step={n_step}"])
    nets = []
    for sb3 in (True, False):
        th.manual_seed(7)  # the target noise's generator, the same for both
        model = make_model(hp, make_vec_env(hp, seed=1), seed=1, log_dir=None, sb3_update=sb3)
        name = "TD3" if td3 else "DDPG"
        assert type(model).__name__ == (name if sb3 else f"Lean{name}")
        assert len(model.critic.q_networks) == (2 if td3 else 1)
        assert (type(model.replay_buffer).__name__ == "NStepReplayBuffer") == (n_step > 1)
        model.learn(500)  # 150 updates after learning_starts
        nets.append([p.detach().clone() for m in (model.actor, model.critic,
                                                   model.actor_target, model.critic_target)
                     for p in m.parameters()])
    assert len(nets[0]) == len(nets[1]) > 0
    for a, b in zip(*nets, strict=True):
        assert th.equal(a, b)
