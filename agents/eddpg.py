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
:class:`EDDPG` adds prioritized replay to it, with three differences each marked
``# PER``: the batch comes with importance-sampling weights, the critic loss is their
weighted mean of squared TD errors, and the TD errors become the new priorities.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.td3.policies import TD3Policy
from torch.nn import functional as F

from agents.per import PrioritizedReplayBuffer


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


def _step(optimizer: th.optim.Optimizer, loss: th.Tensor, params: list[th.Tensor]) -> None:
    """One optimizer step on the gradients of ``loss`` w.r.t. ``params`` only."""
    for p, g in zip(params, th.autograd.grad(loss, params), strict=True):
        p.grad = g  # what zero_grad() + backward() leave in .grad, for these parameters
    optimizer.step()


class LeanDDPG(DDPG):
    """SB3 DDPG with the same update arithmetic and less work per update (see module)."""

    def __init__(self, policy: Any, *args: Any, **kwargs: Any) -> None:
        super().__init__(LeanPolicy if policy == "MlpPolicy" else policy, *args, **kwargs)

    def _batch(self, batch_size: int) -> tuple[Any, th.Tensor | None, Any]:
        """(samples, importance weights or None, what :meth:`_after_critic` needs)."""
        return self.replay_buffer.sample(batch_size, env=self._vec_normalize_env), None, None  # type: ignore[union-attr]

    def _after_critic(self, handle: Any, td: th.Tensor) -> None:
        """Hook after the critic step (PER updates priorities here)."""

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        q, q_target = self.critic.q_networks[0], self.critic_target.q_networks[0]
        mu, mu_target = self.actor.mu, self.actor_target.mu  # SB3: Flatten features = obs
        critic_params: list[th.Tensor] = list(self.critic.parameters())
        actor_params: list[th.Tensor] = list(self.actor.parameters())
        critic_targets: list[th.Tensor] = list(self.critic_target.parameters())
        actor_targets: list[th.Tensor] = list(self.actor_target.parameters())
        actor_losses, critic_losses = [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            data, weights, handle = self._batch(batch_size)
            discounts = data.discounts if data.discounts is not None else self.gamma
            with th.no_grad():
                next_actions = mu_target(data.next_observations).clamp(-1, 1)  # SB3 (1)
                next_q = q_target(th.cat([data.next_observations, next_actions], dim=1))  # (2)
                target_q = data.rewards + (1 - data.dones) * discounts * next_q
            current_q = q(th.cat([data.observations, data.actions], dim=1))
            if weights is None:
                critic_loss, td = F.mse_loss(current_q, target_q), None
            else:
                critic_loss, td = weighted_td_loss(current_q, target_q, weights)  # PER
            critic_losses.append(critic_loss.item())
            _step(self.critic.optimizer, critic_loss, critic_params)
            if td is not None:
                self._after_critic(handle, td)
            if self._n_updates % self.policy_delay == 0:
                obs = data.observations
                actor_loss = -q(th.cat([obs, mu(obs)], dim=1)).mean()
                actor_losses.append(actor_loss.item())
                _step(self.actor.optimizer, actor_loss, actor_params)  # SB3 (3)
                with th.no_grad():  # SB3 (4): target = target * (1 - tau) + tau * param
                    for targets, params in ((critic_targets, critic_params),
                                            (actor_targets, actor_params)):
                        th._foreach_mul_(targets, 1 - self.tau)
                        th._foreach_add_(targets, params, alpha=self.tau)
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if actor_losses:
            self.logger.record("train/actor_loss", float(np.mean(actor_losses)))
        self.logger.record("train/critic_loss", float(np.mean(critic_losses)))


class EDDPG(LeanDDPG):
    """DDPG whose critic update applies PER importance-sampling weights."""

    def __init__(self, *args: Any, per: bool = True, per_kwargs: dict[str, Any] | None = None,
                 **kwargs: Any) -> None:
        if per:
            kwargs.setdefault("replay_buffer_class", PrioritizedReplayBuffer)
            rb_kwargs = dict(kwargs.pop("replay_buffer_kwargs", None) or {})
            rb_kwargs.update(per_kwargs or {})
            if kwargs.get("seed") is not None:
                rb_kwargs.setdefault("seed", kwargs["seed"])
            kwargs["replay_buffer_kwargs"] = rb_kwargs
        self.per = per
        super().__init__(*args, **kwargs)

    def _batch(self, batch_size: int) -> tuple[Any, th.Tensor | None, Any]:
        buffer = self.replay_buffer
        if not isinstance(buffer, PrioritizedReplayBuffer):
            return super()._batch(batch_size)
        batch = buffer.sample_prioritized(batch_size, env=self._vec_normalize_env)  # PER
        return batch.samples, batch.weights, batch.indices

    def _after_critic(self, handle: Any, td: th.Tensor) -> None:
        assert isinstance(self.replay_buffer, PrioritizedReplayBuffer)
        self.replay_buffer.update_priorities(handle, td.cpu().numpy())  # PER
