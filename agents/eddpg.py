"""Enhanced DDPG (paper Sec. III, Algorithm 1): DDPG with prioritized replay.

The other two enhancements live outside the algorithm, as in SB3: Ornstein-Uhlenbeck
exploration is the ``action_noise`` (SB3's ``OrnsteinUhlenbeckActionNoise``, reset at each
episode end by SB3) and adversarial training is the env mixture of
:mod:`agents.wrappers`.

:class:`LeanDDPG` is SB3's DDPG update (``TD3.train`` of stable-baselines3 2.7-2.9, pinned
in pyproject.toml) with the same arithmetic and less work around it; it gives the same
weights bit for bit (``tests/test_per.py``). What it skips, each marked ``# SB3`` below:
1. the target-policy noise: SB3's DDPG draws it and then clips it to [0, 0];
2. the min over critics, of which DDPG has one;
3. the critic's weight gradients of the actor loss, which SB3 computes and then zeroes
   before they are used (``autograd.grad`` asks for the actor's only);
4. the per-parameter Python loop of the Polyak update (one ``_foreach`` call per net);
   and train-mode switches when the mode is already right.
:class:`LeanTD3` is the same update with TD3's three changes (twin critics and the
smaller target, clipped target-policy noise, the actor every ``policy_delay`` updates),
also bit for bit with SB3's ``TD3``; :class:`ETD3` is TD3 with EDDPG's prioritized replay.
:class:`EDDPG` adds prioritized replay to it, with three differences each marked
``# PER``: the batch comes with importance-sampling weights, the critic loss is their
weighted mean of squared TD errors, and the TD errors become the new priorities.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import torch as th
from stable_baselines3 import DDPG, TD3
from stable_baselines3.common.buffers import NStepReplayBuffer, ReplayBuffer
from stable_baselines3.td3.policies import TD3Policy
from torch.nn import functional as F

from agents.per import NStepPrioritizedReplayBuffer, PrioritizedReplayBuffer


def weighted_td_loss(current_q: th.Tensor, target_q: th.Tensor,
                     weights: th.Tensor | None) -> tuple[th.Tensor, th.Tensor]:
    """Critic loss mean(w * (Q - y)^2) (plain MSE without weights) and the TD errors."""
    td = current_q - target_q
    sq = td.pow(2)
    loss = (weights * sq).mean() if weights is not None else sq.mean()
    return loss, td.detach()


class LeanPolicy(TD3Policy):
    """TD3/DDPG policy that skips a train-mode switch to the mode it is already in."""

    def set_training_mode(self, mode: bool) -> None:
        if self.training != mode:  # SB3 walks every submodule on each call
            super().set_training_mode(mode)


def step(optimizer: th.optim.Optimizer, loss: th.Tensor, params: list[Any]) -> None:
    """One optimizer step on the gradients of ``loss`` w.r.t. ``params`` only: what
    zero_grad() + backward() leave in .grad, for these parameters. Made contiguous,
    because torch's fused Adam steps a gradient laid out otherwise than its parameter as
    if it were laid out like it (a no-op for the gradients autograd gives these nets)."""
    for p, g in zip(params, th.autograd.grad(loss, params), strict=True):
        p.grad = g.contiguous()
    optimizer.step()


def polyak(targets: list[Any], params: list[Any], tau: float) -> None:
    """SB3's target update, target = target * (1 - tau) + tau * param, one ``_foreach``
    call per list."""
    with th.no_grad():
        th._foreach_mul_(targets, 1 - tau)
        th._foreach_add_(targets, params, alpha=tau)


class _LeanUpdate:
    """SB3's ``TD3.train`` with the same arithmetic and less work (see module); shared by
    :class:`LeanDDPG` (one critic, no target noise, every update) and :class:`LeanTD3`
    (twin critics, clipped target-policy noise, delayed actor)."""

    # (observation, its actions as ``predict`` gives them), set by batched mode, which
    # computes K seeds' actions in one stacked pass (:mod:`agents.batched`); used once
    actions_ahead: tuple[np.ndarray, np.ndarray] | None = None

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = False) -> tuple[np.ndarray, Any]:
        """SB3's, or the actions given ahead for this very observation (same object)."""
        ahead, self.actions_ahead = self.actions_ahead, None
        if ahead is not None and ahead[0] is observation:
            return ahead[1], state
        return super().predict(observation, state, episode_start, deterministic)  # type: ignore[misc]

    def _batch(self, batch_size: int) -> tuple[Any, th.Tensor | None, Any]:
        """(samples, importance weights or None, what :meth:`_after_critic` needs)."""
        return self.replay_buffer.sample(batch_size, env=self._vec_normalize_env), None, None  # type: ignore[attr-defined]

    def _after_critic(self, handle: Any, td: th.Tensor) -> None:
        """Hook after the critic step (PER updates priorities here)."""

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        m: Any = self  # the SB3 algorithm this is mixed into
        m.policy.set_training_mode(True)
        m._update_learning_rate([m.actor.optimizer, m.critic.optimizer])
        qs, q_targets = list(m.critic.q_networks), list(m.critic_target.q_networks)
        mu, mu_target = m.actor.mu, m.actor_target.mu  # SB3: Flatten features = obs
        critic_params: list[th.Tensor] = list(m.critic.parameters())
        actor_params: list[th.Tensor] = list(m.actor.parameters())
        critic_targets: list[th.Tensor] = list(m.critic_target.parameters())
        actor_targets: list[th.Tensor] = list(m.actor_target.parameters())
        # TD3 smooths the target action; SB3's DDPG draws that noise and clips it to 0 (SB3 1)
        smooth = m.target_noise_clip > 0 and m.target_policy_noise > 0
        actor_losses, critic_losses = [], []
        for _ in range(gradient_steps):
            m._n_updates += 1
            data, weights, handle = self._batch(batch_size)
            discounts = data.discounts if data.discounts is not None else m.gamma
            with th.no_grad():
                next_actions = mu_target(data.next_observations)
                if smooth:  # TD3: clipped Gaussian noise on the target action
                    noise = data.actions.clone().data.normal_(0, m.target_policy_noise)
                    next_actions = next_actions + noise.clamp(-m.target_noise_clip,
                                                              m.target_noise_clip)
                next_actions = next_actions.clamp(-1, 1)
                x = th.cat([data.next_observations, next_actions], dim=1)
                if len(q_targets) == 1:
                    next_q = q_targets[0](x)  # SB3 (2)
                else:  # TD3: the smaller of the twin critics' targets
                    next_q, _ = th.min(th.cat([qt(x) for qt in q_targets], dim=1), dim=1,
                                       keepdim=True)
                target_q = data.rewards + (1 - data.dones) * discounts * next_q
            sa = th.cat([data.observations, data.actions], dim=1)
            current = [q(sa) for q in qs]
            td: th.Tensor | None = None
            if weights is None and len(qs) == 1:
                critic_loss = F.mse_loss(current[0], target_q)
            elif weights is None:  # SB3's sum over the critics
                critic_loss = cast(th.Tensor, sum(F.mse_loss(c, target_q) for c in current))
            else:  # PER: every critic's weighted loss; the first critic's TD errors
                parts = [weighted_td_loss(c, target_q, weights) for c in current]
                critic_loss, td = cast(th.Tensor, sum(p[0] for p in parts)), parts[0][1]
            critic_losses.append(critic_loss.item())
            step(m.critic.optimizer, critic_loss, critic_params)
            if td is not None:
                self._after_critic(handle, td)
            if m._n_updates % m.policy_delay == 0:
                obs = data.observations
                actor_loss = -qs[0](th.cat([obs, mu(obs)], dim=1)).mean()
                actor_losses.append(actor_loss.item())
                step(m.actor.optimizer, actor_loss, actor_params)  # SB3 (3)
                polyak(critic_targets, critic_params, m.tau)  # SB3 (4)
                polyak(actor_targets, actor_params, m.tau)
        m.logger.record("train/n_updates", m._n_updates, exclude="tensorboard")
        if actor_losses:
            m.logger.record("train/actor_loss", float(np.mean(actor_losses)))
        m.logger.record("train/critic_loss", float(np.mean(critic_losses)))


class LeanDDPG(_LeanUpdate, DDPG):
    """SB3 DDPG with the same update arithmetic and less work per update (see module)."""

    def __init__(self, policy: Any, *args: Any, **kwargs: Any) -> None:
        super().__init__(LeanPolicy if policy == "MlpPolicy" else policy, *args, **kwargs)


class LeanTD3(_LeanUpdate, TD3):
    """SB3 TD3 (Fujimoto et al., "Addressing Function Approximation Error in Actor-Critic
    Methods", ICML 2018: twin critics, target-policy smoothing, delayed actor) on the same
    lean update; the same weights as SB3's ``TD3`` bit for bit (``tests/test_per.py``)."""

    def __init__(self, policy: Any, *args: Any, **kwargs: Any) -> None:
        super().__init__(LeanPolicy if policy == "MlpPolicy" else policy, *args, **kwargs)


# The buffer a recipe asks for -> the same buffer with prioritized draws.
PRIORITIZED: dict[type, type[PrioritizedReplayBuffer]] = {
    ReplayBuffer: PrioritizedReplayBuffer, NStepReplayBuffer: NStepPrioritizedReplayBuffer}


class _PER:
    """Prioritized replay on a lean update: PER importance-sampling weights in the critic
    loss, TD errors back as priorities. ``per`` makes the buffer the recipe names (SB3's
    ``ReplayBuffer`` unless ``replay_buffer_class`` says otherwise) prioritized, unless it
    is already."""

    def __init__(self, *args: Any, per: bool = True, per_kwargs: dict[str, Any] | None = None,
                 **kwargs: Any) -> None:
        if per:
            base = kwargs.get("replay_buffer_class") or ReplayBuffer
            prioritized = (base if issubclass(base, PrioritizedReplayBuffer)
                           else PRIORITIZED.get(base))
            if prioritized is None:
                raise ValueError(f"per=True: no prioritized {base.__name__}; one of "
                                 f"{', '.join(b.__name__ for b in PRIORITIZED)}")
            kwargs["replay_buffer_class"] = prioritized
            rb_kwargs = dict(kwargs.pop("replay_buffer_kwargs", None) or {})
            rb_kwargs.update(per_kwargs or {})
            if kwargs.get("seed") is not None:
                rb_kwargs.setdefault("seed", kwargs["seed"])
            kwargs["replay_buffer_kwargs"] = rb_kwargs
        self.per = per
        super().__init__(*args, **kwargs)

    def _batch(self, batch_size: int) -> tuple[Any, th.Tensor | None, Any]:
        buffer = self.replay_buffer  # type: ignore[attr-defined]
        if not isinstance(buffer, PrioritizedReplayBuffer):
            return super()._batch(batch_size)  # type: ignore[misc]
        batch = buffer.sample_prioritized(batch_size, env=self._vec_normalize_env)  # type: ignore[attr-defined]  # PER
        return batch.samples, batch.weights, batch.indices

    def _after_critic(self, handle: Any, td: th.Tensor) -> None:
        buffer = self.replay_buffer  # type: ignore[attr-defined]
        assert isinstance(buffer, PrioritizedReplayBuffer)
        buffer.update_priorities(handle, td.cpu().numpy())  # PER


class EDDPG(_PER, LeanDDPG):
    """DDPG whose critic update applies PER importance-sampling weights."""


class ETD3(_PER, LeanTD3):
    """TD3 with EDDPG's prioritized replay (its OU noise and adversarial mixture come, as
    for EDDPG, from the action noise and the env)."""
