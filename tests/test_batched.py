"""The batched update of K seeds equals K single-seed updates of the shipped classes on
the same batches (to float tolerance), and a batched run writes today's checkpoints."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch as th
from conftest import TINY, bench_here, cli, one_line_error
from safetensors.torch import load_file

from agents.batched import SeedRNG, StackedUpdate
from agents.checkpoint import ACTOR_FILE, CARD_FILE, load_checkpoint
from agents.config import load_config
from agents.seedrun import SeedRun, SeedState
from agents.train import make_model, make_vec_env

K, UPDATES = 3, 120


def _models(agent: str, sets: list[str]):
    hp = load_config(agent, [*TINY, "learning_starts=300", *sets])
    models, rngs = [], []
    for seed in range(K):
        m = make_model(hp, make_vec_env(hp, seed), seed, None)
        rngs.append(SeedRNG())  # the seed's global RNGs, as its own run would have them
        with rngs[-1]:
            m.learn(total_timesteps=300)  # warm-up rollouts fill its replay buffer
        models.append(m)
    return hp, models, rngs


def _weights(m) -> list[th.Tensor]:
    nets = [m.actor.mu, m.actor_target.mu, *m.critic.q_networks, *m.critic_target.q_networks]
    return [p.detach().clone() for net in nets for p in net.parameters()]


@pytest.mark.parametrize(("agent", "sets"), [("ddpg", []), ("ddpg", ["td3=true"]),
                                             ("ddpg", ["td3=true", "n_step=3"]),
                                             ("eddpg", ["td3=true"]), ("eddpg", ["n_step=3"])],
                         ids=["ddpg", "td3", "td3-n-step", "etd3-per", "eddpg-per-n-step"])
def test_the_stacked_update_equals_k_single_seed_updates(agent, sets):
    hp, single, rngs_a = _models(agent, sets)
    _, stacked, rngs_b = _models(agent, sets)
    for m, rng in zip(single, rngs_a, strict=True):
        with rng:
            for _ in range(UPDATES):
                m.train(gradient_steps=1, batch_size=hp.batch_size)  # the shipped class
    update = StackedUpdate(stacked, rngs_b)
    for _ in range(UPDATES):
        update.train(1, hp.batch_size)
    for a, b in zip(single, stacked, strict=True):
        assert a._n_updates == b._n_updates == UPDATES
        for wa, wb in zip(_weights(a), _weights(b), strict=True):
            assert th.allclose(wa, wb, rtol=1e-4, atol=1e-5), (wa - wb).abs().max()
    moved = max((wa - w0).abs().max().item() for wa, w0 in zip(
        _weights(single[0]), _weights(_models(agent, sets)[1][0]), strict=True))
    assert moved > 1e-3  # the updates changed the weights far beyond the tolerance


def test_a_batched_run_writes_each_seed_a_checkpoint_in_todays_format(tmp_path):
    out = tmp_path / "runs"
    r = bench_here("train", "--agent", "ddpg", "--seeds", "0-1", "--batched", "--steps",
                   "800", "--out", str(out), "--no-progress",
                   *[a for s in TINY for a in ("--set", s)])
    assert json.loads(r.stdout.splitlines()[-1])["trained"] == [0, 1]
    actors = []
    for s in (0, 1):
        folder = out / f"seed{s}"
        assert SeedRun(folder).state() is SeedState.DONE
        card = json.loads((folder / CARD_FILE).read_text())
        assert card["seed"] == s and card["batched_seeds"] == [0, 1] and card["complete"]
        actors.append(load_checkpoint(folder))  # loads as any agent's checkpoint
    a, b = (load_file(out / f"seed{s}" / ACTOR_FILE) for s in (0, 1))
    assert any(not th.equal(a[k], b[k]) for k in a)  # two seeds, two agents
    again = bench_here("train", "--agent", "ddpg", "--seeds", "0-1", "--batched", "--steps",
                       "800", "--out", str(out), "--no-progress",
                       *[a for s in TINY for a in ("--set", s)])
    assert "seed 0: already trained" in again.stdout


def test_batched_goes_with_seeds_on_one_process():
    one_line_error(cli("train", "--agent", "ddpg", "--batched"), r"--batched goes with --seeds")
    one_line_error(cli("train", "--agent", "ddpg", "--seeds", "0-1", "--batched",
                       "--workers", "2"), r"one process on one thread")


@pytest.mark.parametrize("agent", ["ddpg", "eddpg"], ids=["gaussian", "ou-per-adversarial"])
def test_each_batched_seed_draws_its_own_random_stream_as_its_own_run_would(agent):
    """Rollouts only (no updates): a seed of a batched run fills its replay buffer as its
    own run does (its actor's actions come from the stacked pass: equal to float
    tolerance), ends in the same RNG states bit for bit, and leaves the global RNG as it
    found it."""
    from agents.batched import learn_batched

    hp = load_config(agent, [*TINY])
    single = []
    for seed in range(K):
        m = make_model(hp, make_vec_env(hp, seed), seed, None)
        m.gradient_steps = 0
        m.learn(total_timesteps=400)  # past learning_starts: the policy acts, noise added
        single.append((m, np.random.get_state()[1].copy(), th.get_rng_state()))  # noqa: NPY002
    batched, rngs = [], []
    for seed in range(K):
        batched.append(make_model(hp, make_vec_env(hp, seed), seed, None))
        batched[-1].gradient_steps = 0
        rngs.append(SeedRNG())
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    learn_batched(batched, rngs, 400)
    assert np.array_equal(np.random.get_state()[1], before)  # noqa: NPY002
    for (a, np_state, th_state), b, rng in zip(single, batched, rngs, strict=True):
        ra, rb = a.replay_buffer, b.replay_buffer
        assert ra.pos == rb.pos > 0
        for name in ("observations", "actions", "rewards"):
            assert np.allclose(getattr(ra, name), getattr(rb, name), atol=1e-5), name
        assert np.array_equal(ra.dones, rb.dones)
        assert np.array_equal(np_state, rng.np[1])
        assert th.equal(th_state, rng.gen.get_state())
