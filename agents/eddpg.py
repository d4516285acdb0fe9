"""Enhanced DDPG (paper Sec. III, Algorithm 1): DDPG with prioritized replay.

The other two enhancements live outside the algorithm, as in SB3: Ornstein-Uhlenbeck
exploration is the ``action_noise`` (SB3's ``OrnsteinUhlenbeckActionNoise``, reset at each
episode end by SB3) and adversarial training is the env mixture of
:mod:`agents.wrappers`. Only ``train()`` differs from SB3's DDPG/TD3: with a
:class:`~agents.per.PrioritizedReplayBuffer` the critic loss is weighted by the
importance-sampling weights and the TD errors become the new priorities.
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
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        buffer = self.replay_buffer
        assert buffer is not None
        actor_losses, critic_losses = [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            weights, indices = None, None
            if isinstance(buffer, PrioritizedReplayBuffer):
                batch = buffer.sample_prioritized(batch_size, env=self._vec_normalize_env)
                data, weights, indices = batch.samples, batch.weights, batch.indices
            else:
                data = buffer.sample(batch_size, env=self._vec_normalize_env)
            with th.no_grad():
                next_q = self.critic_target(data.next_observations,
                                            self.actor_target(data.next_observations))[0]
                target_q = data.rewards + (1 - data.dones) * self.gamma * next_q
            current_q = self.critic(data.observations, data.actions)[0]
            critic_loss, td = weighted_td_loss(current_q, target_q, weights)
            critic_losses.append(critic_loss.item())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()
            if isinstance(buffer, PrioritizedReplayBuffer) and indices is not None:
                buffer.update_priorities(indices, td.cpu().numpy())

            if self._n_updates % self.policy_delay == 0:
                actor_loss = -self.critic.q1_forward(data.observations,
                                                     self.actor(data.observations)).mean()
                actor_losses.append(actor_loss.item())
                self.actor.optimizer.zero_grad()
                actor_loss.backward()
                self.actor.optimizer.step()
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if actor_losses:
            self.logger.record("train/actor_loss", float(np.mean(actor_losses)))
        self.logger.record("train/critic_loss", float(np.mean(critic_losses)))
