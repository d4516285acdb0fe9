"""Enhanced DDPG (paper Sec. III, Algorithm 1): DDPG with prioritized replay.

The other two enhancements live outside the algorithm, as in SB3: Ornstein-Uhlenbeck
exploration is the ``action_noise`` (SB3's ``OrnsteinUhlenbeckActionNoise``, reset at each
episode end by SB3) and adversarial training is the env mixture of
:mod:`agents.wrappers`. Without prioritized replay (``per=False``) :meth:`EDDPG.train` is
SB3's own. With it, ``train`` is SB3's ``TD3.train`` (stable-baselines3 2.7-2.9, which
this is written against; pinned in pyproject.toml) with exactly three differences, each
marked ``# PER``: the batch comes with importance-sampling weights, the critic loss is
their weighted mean of squared TD errors, and the TD errors become the new priorities.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.common.utils import polyak_update

from agents.per import PrioritizedReplayBuffer


def weighted_td_loss(current_q: th.Tensor, target_q: th.Tensor,
                     weights: th.Tensor | None) -> tuple[th.Tensor, th.Tensor]:
    """Critic loss mean(w * (Q - y)^2) (plain MSE without weights) and the TD errors."""
    td = current_q - target_q
    sq = td.pow(2)
    loss = (weights * sq).mean() if weights is not None else sq.mean()
    return loss, td.detach()


class EDDPG(DDPG):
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

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        buffer = self.replay_buffer
        if not isinstance(buffer, PrioritizedReplayBuffer):
            return super().train(gradient_steps, batch_size)
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        actor_losses, critic_losses = [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            batch = buffer.sample_prioritized(batch_size, env=self._vec_normalize_env)  # PER
            replay_data = batch.samples
            discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma
            with th.no_grad():
                noise = replay_data.actions.clone().data.normal_(0, self.target_policy_noise)
                noise = noise.clamp(-self.target_noise_clip, self.target_noise_clip)
                next_actions = (self.actor_target(replay_data.next_observations)
                                + noise).clamp(-1, 1)
                next_q = th.cat(self.critic_target(replay_data.next_observations, next_actions),
                                dim=1)
                next_q, _ = th.min(next_q, dim=1, keepdim=True)
                target_q = replay_data.rewards + (1 - replay_data.dones) * discounts * next_q
            current_q = self.critic(replay_data.observations, replay_data.actions)
            losses = [weighted_td_loss(q, target_q, batch.weights) for q in current_q]  # PER
            critic_loss = sum(loss for loss, _ in losses)
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.item())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()
            buffer.update_priorities(batch.indices, losses[0][1].cpu().numpy())  # PER

            if self._n_updates % self.policy_delay == 0:
                actor_loss = -self.critic.q1_forward(replay_data.observations,
                                                     self.actor(replay_data.observations)).mean()
                actor_losses.append(actor_loss.item())
                self.actor.optimizer.zero_grad()
                actor_loss.backward()
                self.actor.optimizer.step()
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
                polyak_update(self.critic_batch_norm_stats,
                              self.critic_batch_norm_stats_target, 1.0)
                polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target,
                              1.0)

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if actor_losses:
            self.logger.record("train/actor_loss", float(np.mean(actor_losses)))
        self.logger.record("train/critic_loss", float(np.mean(critic_losses)))
