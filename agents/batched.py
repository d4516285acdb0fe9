"""K training seeds in one process, their networks stacked (``bench train --seeds 0-4
--batched``).

Each seed is an ordinary SB3 model of its recipe (:func:`agents.train.make_model`: its own
envs, action noise, replay buffer with PER's priorities, and RNG): it collects its own
transitions and draws its own random streams (:class:`SeedRNG`: the numpy and torch
streams a single-seed run draws its noise, uniform batches and TD3's target noise from,
as generators of their own, so no global state is swapped per step). Shared are the
actors' forward pass in the rollout (the K seeds' observations through the stacked actor
in one pass, handed to each seed's SB3 loop as its policy's actions) and the update:
:class:`StackedUpdate` holds the K seeds' actors, critics and targets as stacked weights,
``(K, in, out)`` per layer (each seed's ``Linear`` weight is a transposed view of its
slice: laid out so, the products and their weight gradients are contiguous), runs one
batched matrix product (``bmm``) per layer for all K, and steps one fused Adam over
the stacked weights; the loss is the sum of the K seeds' own losses, so each seed's
gradient is its own. The seeds' networks are views of the stacked weights, so they act
with, and checkpoint, what the update made. The arithmetic is the lean update's
(:class:`agents.eddpg.LeanDDPG` / ``LeanTD3`` / ``EDDPG`` / ``ETD3``) per seed, summed in
another order: equal to float tolerance (``tests/test_batched.py``), not bit for bit, so a
batched seed is another sample of its recipe, not the single-seed run's copy.

Why: with [64, 64] networks and batch 256 an update is mostly per-operation overhead, and
K seeds pay it once (``bench perf --train``, lever ``batched_5``). The stacked rollout
pass gives each seed's actions to float tolerance, not bit for bit (below 4 envs torch's
``Linear`` takes another kernel), so a seed's rollouts match its own run's to float
tolerance while it acts with the same weights.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from torch import nn

from agents.eddpg import polyak, step
from agents.noise import bind as bind_noise
from agents.per import PrioritizedReplayBuffer
from bench.errors import BenchError


class SeedRNG:
    """One seed's random streams: numpy's legacy generator (where a single-seed run draws
    SB3's action noise and uniform replay from: the global one) and torch's (TD3's
    target-policy noise), copied from the global ones at creation (call it right after
    the seed's model). Batched mode draws from them directly: the seed's noise is bound to
    :attr:`rs` (:func:`agents.noise.bind`), its uniform batches and TD3's target noise are
    drawn from :attr:`rs` and :attr:`gen`. ``with rng:`` lends them to the global
    generators, for code that draws from those (SB3's own samplers, a warm-up ``learn``).
    Python's ``random`` is left alone: nothing in a training run draws from it."""

    def __init__(self) -> None:
        self.rs = np.random.RandomState()  # the legacy stream SB3 draws from
        self.rs.set_state(np.random.get_state())  # noqa: NPY002
        self.gen = th.Generator()
        self.gen.set_state(th.get_rng_state())

    @property
    def np(self) -> tuple[Any, ...]:
        """numpy's state of this seed (as ``np.random.get_state()`` gives it)."""
        return self.rs.get_state()  # type: ignore[return-value]

    def __enter__(self) -> SeedRNG:
        self._outer = (np.random.get_state(), th.get_rng_state())  # noqa: NPY002
        np.random.set_state(self.rs.get_state())  # noqa: NPY002
        th.set_rng_state(self.gen.get_state())
        return self

    def __exit__(self, *exc: Any) -> None:
        self.rs.set_state(np.random.get_state())  # noqa: NPY002
        self.gen.set_state(th.get_rng_state())
        np.random.set_state(self._outer[0])  # noqa: NPY002
        th.set_rng_state(self._outer[1])


def _uniform(rb: ReplayBuffer, batch_size: int, rs: np.random.RandomState
             ) -> tuple[np.ndarray, ...]:
    """SB3's ``ReplayBuffer.sample`` (the same two draws, here from ``rs``, the same rows),
    as numpy arrays: obs, actions, next obs, dones (not timeouts), rewards. The rows are
    taken from the buffer's (steps x envs) rows flattened: one index, not two."""
    upper = rb.buffer_size if rb.full else rb.pos
    bi = rs.randint(0, upper, size=batch_size)
    ei = rs.randint(0, high=rb.n_envs, size=(batch_size,))
    i = bi * rb.n_envs + ei

    def take(a: np.ndarray) -> np.ndarray:
        return a.reshape(-1, *a.shape[2:]).take(i, axis=0)

    return (take(rb.observations), take(rb.actions), take(rb.next_observations),
            (take(rb.dones) * (1 - take(rb.timeouts))).reshape(-1, 1),
            take(rb.rewards).reshape(-1, 1))


class StackedMLP:
    """The K seeds' copies of one network (Linear layers with ReLU between), stacked;
    each seed's module then holds views of the stacked weights."""

    def __init__(self, nets: list[nn.Sequential], tanh: bool) -> None:
        layers = [[m for m in net if isinstance(m, nn.Linear)] for net in nets]
        self.tanh = tanh
        self.weights: list[nn.Parameter] = []
        self.biases: list[nn.Parameter] = []
        for i in range(len(layers[0])):
            w = nn.Parameter(th.stack([ls[i].weight.detach().T for ls in layers]).contiguous())
            b = nn.Parameter(th.stack([ls[i].bias.detach() for ls in layers])[:, None, :]
                             .contiguous())
            for k, ls in enumerate(layers):  # the seed's module reads the stacked weights
                ls[i].weight = nn.Parameter(w.data[k].T, requires_grad=False)
                ls[i].bias = nn.Parameter(b.data[k, 0], requires_grad=False)
            self.weights.append(w)
            self.biases.append(b)

    def params(self) -> list[nn.Parameter]:
        return [p for wb in zip(self.weights, self.biases, strict=True) for p in wb]

    def __call__(self, x: th.Tensor) -> th.Tensor:
        """(K, B, in) -> (K, B, out). The bias and the activations overwrite the
        products (whose gradients need only their inputs): at K x 256 rows a new tensor
        per step costs more than the step itself, and ``baddbmm`` first copies the bias
        over all rows."""
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = th.bmm(x, w).add_(b)
            if i < last:
                x = th.relu_(x)
        return th.tanh_(x) if self.tanh else x


class StackedUpdate:
    """The lean update of K models of one recipe, on stacked networks."""

    def __init__(self, models: list[Any], rngs: list[SeedRNG]) -> None:
        m0 = models[0]
        self.models, self.rngs = models, rngs
        self.actor = StackedMLP([m.actor.mu for m in models], tanh=True)
        self.actor_target = StackedMLP([m.actor_target.mu for m in models], tanh=True)
        n_q = len(m0.critic.q_networks)
        self.qs = [StackedMLP([m.critic.q_networks[i] for m in models], tanh=False)
                   for i in range(n_q)]
        self.q_targets = [StackedMLP([m.critic_target.q_networks[i] for m in models],
                                     tanh=False) for i in range(n_q)]
        opt_cls, kwargs = type(m0.actor.optimizer), dict(m0.policy.optimizer_kwargs)
        lr = m0.lr_schedule(1.0)
        self.critic_params = [p for q in self.qs for p in q.params()]
        self.actor_params = self.actor.params()
        self.critic_opt = opt_cls(self.critic_params, lr=lr, **kwargs)
        self.actor_opt = opt_cls(self.actor_params, lr=lr, **kwargs)
        self.targets = ([p for q in self.q_targets for p in q.params()],
                        self.actor_target.params())

    def draw(self, m: Any, rng: SeedRNG, gradient_steps: int, batch_size: int
             ) -> list[tuple[Any, Any]]:
        """What ``gradient_steps`` single-seed updates of ``m`` draw from their RNGs, in
        their order, here from the seed's ``rng``: each update's batch (none for PER,
        which samples from its own RNG, after the priorities of the update before) and
        TD3's target-policy noise. Another buffer (n-step returns) samples with SB3's own
        sampler, from the global RNGs: ``rng`` is lent to them once for all the draws."""
        rb = m.replay_buffer
        if isinstance(rb, PrioritizedReplayBuffer) or (
                type(rb) is ReplayBuffer and not rb.optimize_memory_usage):
            return self._plan(m, rng, gradient_steps, batch_size)
        with rng:
            return self._plan(m, None, gradient_steps, batch_size)

    def _plan(self, m: Any, rng: SeedRNG | None, gradient_steps: int, batch_size: int
              ) -> list[tuple[Any, Any]]:
        """:meth:`draw`'s draws from ``rng``'s generators, or (None) the global ones."""
        plan = []
        per = isinstance(m.replay_buffer, PrioritizedReplayBuffer)
        for _ in range(gradient_steps):
            if per:
                data: Any = None  # sampled at the update, after the priorities before it
            elif rng is not None:
                data = _uniform(m.replay_buffer, batch_size, rng.rs)
            else:
                data, _, _ = m._batch(batch_size)
            noise = (th.empty(batch_size, m.action_space.shape[0]).normal_(
                0, m.target_policy_noise, generator=None if rng is None else rng.gen).clamp(
                -m.target_noise_clip, m.target_noise_clip) if self.smooth else None)
            plan.append((data, noise))
        return plan

    def act(self, observations: list[np.ndarray]) -> np.ndarray:
        """The K seeds' actors on their observations (K x (n_envs, obs)), one stacked
        pass: ``(K, n_envs, actions)`` in [-1, 1], as each seed's actor gives them."""
        with th.no_grad():
            return self.actor(th.as_tensor(np.stack(observations)).float()).numpy()

    @property
    def smooth(self) -> bool:
        m0 = self.models[0]
        return bool(m0.target_noise_clip > 0 and m0.target_policy_noise > 0)

    def train(self, gradient_steps: int, batch_size: int) -> None:
        """``gradient_steps`` updates of every seed, each drawing from its own streams."""
        plans = [self.draw(m, rng, gradient_steps, batch_size)
                 for m, rng in zip(self.models, self.rngs, strict=True)]
        self.run(plans, batch_size)

    def run(self, plans: list[list[tuple[Any, Any]]], batch_size: int) -> None:
        """The updates of :meth:`draw`'s plans, one per seed."""
        models, m0 = self.models, self.models[0]
        lr = m0.lr_schedule(m0._current_progress_remaining)
        for opt in (self.critic_opt, self.actor_opt):
            for group in opt.param_groups:
                group["lr"] = lr
        for g in range(len(plans[0])):
            steps = [p[g] for p in plans]
            weights, handles = [], []
            batch = []
            for m, (data, _) in zip(models, steps, strict=True):
                m._n_updates += 1
                w = h = None
                if data is None:  # PER: sampled now, from the priorities so far
                    data, w, h = m._batch(batch_size)
                batch.append(data)
                weights.append(w)
                handles.append(h)
            noises = [n for _, n in steps if n is not None]
            self._update(_stacked(batch, m0.gamma), weights, handles, noises, m0)

    def _update(self, b: tuple[th.Tensor, ...], weights: list[Any], handles: list[Any],
                noises: list[th.Tensor], m0: Any) -> None:
        obs, act, nxt, done, rew, disc = b
        with th.no_grad():
            na = self.actor_target(nxt)
            if noises:
                na = na + th.stack(noises)
            x = th.cat([nxt, na.clamp_(-1, 1)], dim=2)
            if len(self.q_targets) == 1:
                nq = self.q_targets[0](x)
            else:
                nq, _ = th.min(th.cat([qt(x) for qt in self.q_targets], dim=2), dim=2,
                               keepdim=True)
            y = rew + (1 - done) * disc * nq
        sa = th.cat([obs, act], dim=2)
        current = [q(sa) for q in self.qs]
        per = weights[0] is not None
        w: Any = th.stack(weights) if per else 1.0
        # each seed's loss is its own mean over its batch; their sum has the K gradients
        losses = [(w * (c - y) ** 2 if per else (c - y) ** 2).mean(dim=(1, 2)).sum()
                  for c in current]
        step(self.critic_opt, sum(losses[1:], losses[0]), self.critic_params)
        if per:
            td = (current[0] - y).detach()
            for k, m in enumerate(self.models):
                assert isinstance(m.replay_buffer, PrioritizedReplayBuffer)
                m.replay_buffer.update_priorities(handles[k], td[k].cpu().numpy())
        if m0._n_updates % m0.policy_delay == 0:
            actor_loss = -self.qs[0](th.cat([obs, self.actor(obs)], dim=2)).mean(
                dim=(1, 2)).sum()
            step(self.actor_opt, actor_loss, self.actor_params)
            polyak(self.targets[0], self.critic_params, m0.tau)
            polyak(self.targets[1], self.actor_params, m0.tau)


def _stacked(batch: list[Any], gamma: float) -> tuple[Any, ...]:
    """(K, B, .) tensors of the K seeds' batches: obs, actions, next obs, dones, rewards,
    and the discounts (the float gamma unless the buffer gives each sample its own)."""
    if isinstance(batch[0], tuple) and not hasattr(batch[0], "observations"):
        return (*(th.from_numpy(np.stack([d[i] for d in batch])) for i in range(5)), gamma)
    disc = (th.stack([d.discounts for d in batch]) if batch[0].discounts is not None
            else gamma)
    return (*(th.stack([getattr(d, k) for d in batch]) for k in
              ("observations", "actions", "next_observations", "dones", "rewards")), disc)


def learn_batched(models: list[Any], rngs: list[SeedRNG], total: int,
                  callbacks: list[Any] | None = None, reset: bool = True,
                  update: StackedUpdate | None = None) -> StackedUpdate:
    """SB3's off-policy ``learn`` loop for K models of one recipe at once: the stacked
    actor acts for all K, each collects its rollout (its noise from its own stream), then
    one stacked update trains all (every model
    runs the whole budget: a callback that stops its run early is refused). ``reset``
    False: ``total`` more steps, as SB3's ``learn(reset_num_timesteps=False)``."""
    cbs = callbacks or [None] * len(models)
    update = update or StackedUpdate(models, rngs)
    wrapped = []
    for m, rng, cb in zip(models, rngs, cbs, strict=True):
        with rng:
            end, c = m._setup_learn(total, cb, reset_num_timesteps=reset)
            c.on_training_start(locals(), globals())
        wrapped.append(c)
    total = end
    m0 = models[0]
    for m, rng in zip(models, rngs, strict=True):
        bind_noise(m.action_noise, rng.rs)  # each seed's noise from its own stream
    try:
        while m0.num_timesteps < total:
            if m0.num_timesteps >= m0.learning_starts:  # the policy acts: all K at once
                acts = update.act([m._last_obs for m in models])
                for m, a in zip(models, acts, strict=True):  # as SB3's predict gives them
                    m.actions_ahead = (m._last_obs, m.policy.unscale_action(a))
            plans = []
            for m, rng, c in zip(models, rngs, wrapped, strict=True):
                out = m.collect_rollouts(m.env, train_freq=m.train_freq,
                                         action_noise=m.action_noise, callback=c,
                                         learning_starts=m.learning_starts,
                                         replay_buffer=m.replay_buffer, log_interval=None)
                if not out.continue_training:
                    raise RuntimeError("a batched seed's callback stopped its run early")
                if m.num_timesteps > m.learning_starts and m.gradient_steps > 0:
                    plans.append(update.draw(m, rng, m.gradient_steps, m.batch_size))
            if plans:
                update.run(plans, m0.batch_size)
    finally:
        for m in models:
            bind_noise(m.action_noise, None)
    for c in wrapped:
        c.on_training_end()
    return update


def train_batched(agent: str, seeds: list[int], root: Path, steps: int | None = None,
                  overrides: list[str] | None = None, progress: bool = True
                  ) -> list[dict[str, Any]]:
    """Train ``seeds`` of ``agent`` in this process, batched, into ``root/seed<S>``:
    checkpoints, cards and logs as :func:`agents.train.train` writes them; each card
    names the seeds it trained with (``batched_seeds``) and its CPU time is its share.
    Started over, never resumed (a batched run saves no training state)."""
    from agents.resume import Interruptible
    from agents.train import finish, prepare

    th.set_num_threads(1)
    extra = {"batched_seeds": list(seeds)}
    runs, rngs = [], []
    for i, s in enumerate(seeds):
        run = prepare(agent, s, root / f"seed{s}", steps, overrides, progress and i == 0,
                      fresh=True, resumable=False, card_extra=extra)
        if run.mon.stop_on_target:
            raise BenchError("--batched trains every seed for the whole budget: set "
                             "stop_on_target=false")
        run.mon.cpu_share = 1.0 / len(seeds)
        runs.append(run)
        rngs.append(SeedRNG())  # right after its model: the state its own run starts from
    with Interruptible() as stop:
        learn_batched([r.model for r in runs], rngs, runs[0].total, [r.mon for r in runs])
    return [finish(r, stop.interrupted) for r in runs]
