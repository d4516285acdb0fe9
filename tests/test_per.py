"""Prioritized replay: proportional sampling, IS weights, priority updates, wrap-around."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from agents.eddpg import EDDPG, weighted_td_loss
from agents.per import NStepPrioritizedReplayBuffer, PrioritizedReplayBuffer, SumTree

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


def _episodes(buf, steps: int, seed: int) -> None:
    """Random rewards; each env's episodes end by termination or by a time-out."""
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        o = rng.uniform(-1, 1, (2, 3)).astype(np.float32)
        done = rng.random(2) < 0.2
        timeout = done & (rng.random(2) < 0.5)
        buf.add(o, o + 1, rng.uniform(-1, 1, (2, 2)), rng.normal(size=2), done,
                [{"TimeLimit.truncated": bool(t)} for t in timeout])


@pytest.mark.parametrize("steps", [17, 53], ids=["filling", "wrapped"])
def test_n_step_prioritized_samples_equal_sb3_n_step_samples(steps):
    """On the same rows, the n-step PER buffer gives SB3's NStepReplayBuffer's returns,
    discounts, next observations and dones, across episode ends, time-outs, the newest
    row and the wrap-around (SB3 draws the env of each row from numpy's global RNG)."""
    from stable_baselines3.common.buffers import NStepReplayBuffer

    kw = dict(device="cpu", n_envs=2, n_steps=3, gamma=0.9)
    ours, sb3 = NStepPrioritizedReplayBuffer(40, OBS, ACT, seed=0, **kw), NStepReplayBuffer(
        40, OBS, ACT, **kw)
    for buf in (ours, sb3):
        _episodes(buf, steps, seed=3)
    rows = np.arange(ours.buffer_size if ours.full else ours.pos)
    np.random.seed(5)  # noqa: NPY002
    want = sb3._get_samples(rows)
    np.random.seed(5)  # noqa: NPY002
    got = ours._get_samples_env(rows, np.random.randint(0, 2, size=rows.shape), None)  # noqa: NPY002
    for name in ("observations", "actions", "next_observations", "dones", "rewards",
                 "discounts"):
        assert th.equal(getattr(got, name), getattr(want, name)), name
    # rows whose 3 steps were cut by an episode end, rows that ended in a termination
    assert (got.discounts > 0.9 ** 3 + 1e-6).any() and (got.dones > 0).any()


def test_eddpg_with_n_step_returns_samples_them_by_priority():
    from agents.config import load_config
    from agents.train import make_model, make_vec_env

    hp = load_config("eddpg", ["learning_starts=200", "n_envs=2", "buffer_size=2000",
                               "batch_size=32", "net_arch=[16,16]", "n_step=3"])
    model = make_model(hp, make_vec_env(hp, seed=1), seed=1, log_dir=None)
    buf = model.replay_buffer
    assert type(buf) is NStepPrioritizedReplayBuffer and buf.n_steps == 3
    model.learn(400)
    leaves = buf.tree.leaves()[: buf.size() * buf.n_envs]
    assert len(np.unique(np.round(leaves, 8))) > 10  # the n-step TD errors became priorities


def test_per_makes_the_buffer_the_recipe_names_prioritized_and_no_other():
    import gymnasium as gym
    from stable_baselines3.common.buffers import DictReplayBuffer, NStepReplayBuffer

    import bench
    from agents.config import load_config
    from agents.train import make_model, make_vec_env

    hp = load_config("eddpg", ["n_envs=2", "buffer_size=2000", "net_arch=[16,16]",
                               "n_step=3", "per=false"])
    model = make_model(hp, make_vec_env(hp, seed=1), seed=1, log_dir=None)
    assert type(model.replay_buffer) is NStepReplayBuffer  # n-step, drawn uniformly
    with pytest.raises(ValueError, match="no prioritized DictReplayBuffer"):
        EDDPG("MlpPolicy", gym.make(bench.ENV_ID), replay_buffer_class=DictReplayBuffer)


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
