"""Proportional prioritized experience replay on a sum tree.

Reference: Schaul et al., "Prioritized Experience Replay", ICLR 2016 (proportional variant).
P(i) = p_i^alpha / sum_k p_k^alpha;  w_i = (N * P(i))^-beta / max_j w_j, with beta annealed
linearly from ``beta0`` to 1 over ``beta_steps`` samples. New transitions get the largest
priority seen so far, so each is replayed at least once with high probability.
:class:`NStepPrioritizedReplayBuffer` gives the same samples n-step returns: a transition's
priority is that of its n-step TD error (Hessel et al., "Rainbow", AAAI 2018, compose the
two the same way).
"""

from __future__ import annotations

from typing import Any, NamedTuple, cast

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize


class SumTree:
    """Complete binary tree over ``capacity`` leaves; each node holds the sum of its leaves.

    Leaf i lives at index ``capacity - 1 + i``. Updates and batched prefix-sum searches are
    vectorized over the batch, one numpy op per tree level.
    """

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity={capacity} must be >= 1")
        self.capacity = capacity
        self.depth = int(np.ceil(np.log2(capacity))) if capacity > 1 else 0
        self.n_leaves = 1 << self.depth
        self.tree = np.zeros(2 * self.n_leaves - 1)

    @property
    def total(self) -> float:
        return float(self.tree[0])

    def leaves(self) -> np.ndarray:
        return self.tree[self.n_leaves - 1: self.n_leaves - 1 + self.capacity]

    def update(self, idx: np.ndarray, values: np.ndarray) -> None:
        """Set leaf values and refresh every ancestor (duplicates: the last value wins).

        Duplicate parents are recomputed from the same children, so writing them more
        than once is harmless and cheaper than deduplicating each level.
        """
        node = np.asarray(idx, dtype=np.int64) + self.n_leaves - 1
        self.tree[node] = values
        for _ in range(self.depth):
            node = (node - 1) // 2
            self.tree[node] = self.tree[2 * node + 1] + self.tree[2 * node + 2]

    def find(self, prefix: np.ndarray) -> np.ndarray:
        """Leaf index whose cumulative-sum interval contains each prefix value."""
        node = np.zeros(len(prefix), dtype=np.int64)
        prefix = np.array(prefix, dtype=float)
        for _ in range(self.depth):
            left = 2 * node + 1
            go_right = prefix > self.tree[left]
            prefix = np.where(go_right, prefix - self.tree[left], prefix)
            node = np.where(go_right, left + 1, left)
        return np.minimum(node - (self.n_leaves - 1), self.capacity - 1)


class PrioritizedSamples(NamedTuple):
    samples: ReplayBufferSamples
    weights: th.Tensor  # (B, 1) importance-sampling weights, max-normalized
    indices: np.ndarray  # flat buffer indices, for update_priorities


class PrioritizedReplayBuffer(ReplayBuffer):
    """SB3 ``ReplayBuffer`` with proportional prioritized sampling.

    ``sample`` keeps SB3's signature and returns plain samples (so SB3 code paths keep
    working); ``sample_prioritized`` additionally returns IS weights and indices.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        alpha: float = 0.6,
        beta0: float = 0.4,
        beta_steps: int = 100_000,
        eps: float = 1e-6,
        seed: int | None = None,
    ) -> None:
        if optimize_memory_usage:
            raise ValueError("PrioritizedReplayBuffer does not support "
                             "optimize_memory_usage=True (it stores next_observations "
                             "separately); leave it False")
        super().__init__(buffer_size, observation_space, action_space, device, n_envs=n_envs,
                         optimize_memory_usage=optimize_memory_usage,
                         handle_timeout_termination=handle_timeout_termination)
        if not 0 <= alpha:
            raise ValueError(f"alpha={alpha} must be >= 0")
        if not 0 <= beta0 <= 1:
            raise ValueError(f"beta0={beta0} must be in [0, 1]")
        self.alpha, self.beta0, self.beta_steps, self.eps = alpha, beta0, beta_steps, eps
        self.tree = SumTree(self.buffer_size * self.n_envs)
        self.max_priority = 1.0
        self.sampled = 0  # transitions drawn so far, drives the beta schedule
        self.rng = np.random.default_rng(seed)

    @property
    def beta(self) -> float:
        f = min(self.sampled / max(self.beta_steps, 1), 1.0)
        return self.beta0 + f * (1.0 - self.beta0)

    def add(self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray,
            reward: np.ndarray, done: np.ndarray, infos: list[dict[str, Any]]) -> None:
        pos = self.pos
        super().add(obs, next_obs, action, reward, done, infos)
        flat = pos * self.n_envs + np.arange(self.n_envs)
        self.tree.update(flat, np.full(self.n_envs, self.max_priority ** self.alpha))

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> ReplayBufferSamples:
        return self.sample_prioritized(batch_size, env).samples

    def sample_prioritized(self, batch_size: int,
                           env: VecNormalize | None = None) -> PrioritizedSamples:
        total = self.tree.total
        # Stratified: one uniform draw per equal slice of the total mass.
        bounds = np.linspace(0.0, total, batch_size + 1)
        prefix = self.rng.uniform(bounds[:-1], bounds[1:])
        flat = self.tree.find(prefix)
        leaves = self.tree.leaves()
        flat = np.where(leaves[flat] > 0, flat, self._valid_fallback(flat))
        probs = leaves[flat] / total
        w = (self.size() * self.n_envs * probs) ** (-self.beta)
        w = w / w.max()
        self.sampled += batch_size
        batch_inds, env_inds = np.divmod(flat, self.n_envs)
        samples = self._get_samples_env(batch_inds, env_inds, env)
        weights = th.as_tensor(w, dtype=th.float32, device=self.device).reshape(-1, 1)
        return PrioritizedSamples(samples, weights, flat)

    def _valid_fallback(self, flat: np.ndarray) -> np.ndarray:
        """Replace draws that fell on empty leaves (float round-off) by stored ones."""
        return self.rng.integers(0, max(self.size() * self.n_envs, 1), size=len(flat))

    def update_priorities(self, indices: np.ndarray, td_errors: np.ndarray) -> None:
        p = np.abs(np.asarray(td_errors, dtype=float).reshape(-1)) + self.eps
        self.max_priority = max(self.max_priority, float(p.max()))
        self.tree.update(indices, p ** self.alpha)

    def _get_samples_env(self, batch_inds: np.ndarray, env_indices: np.ndarray,
                         env: VecNormalize | None) -> ReplayBufferSamples:
        # SB3's _get_samples draws env indices itself; this variant takes them as given.
        # Box observations: _normalize_obs gives an array (its dict branch is for Dict spaces).
        next_obs = cast(np.ndarray, self._normalize_obs(
            self.next_observations[batch_inds, env_indices, :], env))
        data = (
            cast(np.ndarray, self._normalize_obs(self.observations[batch_inds, env_indices, :],
                                                 env)),
            self.actions[batch_inds, env_indices, :],
            next_obs,
            (self.dones[batch_inds, env_indices]
             * (1 - self.timeouts[batch_inds, env_indices])).reshape(-1, 1),
            self._normalize_reward(self.rewards[batch_inds, env_indices].reshape(-1, 1), env),
        )
        return ReplayBufferSamples(*(self.to_torch(a) for a in data))


class NStepPrioritizedReplayBuffer(PrioritizedReplayBuffer):
    """Prioritized replay whose samples carry n-step returns.

    Each drawn transition t gets SB3's ``NStepReplayBuffer`` target: the discounted sum of
    rewards t .. t+k, where k < ``n_steps`` stops at the episode's first end (termination or
    time-out), the observation and done flag after step t+k, and the bootstrap discount
    ``gamma^(k+1)`` in ``discounts``; the same numbers as SB3's on the same rows
    (``tests/test_per.py``). Priorities, weights and the sum tree are the parent's,
    indexed by t.
    """

    def __init__(self, *args: Any, n_steps: int = 3, gamma: float = 0.99,
                 **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if n_steps < 1:
            raise ValueError(f"n_steps={n_steps} must be >= 1")
        self.n_steps, self.gamma = n_steps, gamma

    def _get_samples_env(self, batch_inds: np.ndarray, env_indices: np.ndarray,
                         env: VecNormalize | None) -> ReplayBufferSamples:
        # The row before pos is the newest; the one at pos is the oldest (or empty): a
        # sequence must not run from one into the other, so the newest row ends one for
        # now, a time-out where it is not a termination (as SB3 does).
        last = self.pos - 1
        saved = self.timeouts[last].copy()
        self.timeouts[last] = np.logical_or(saved, np.logical_not(self.dones[last]))
        try:
            rows = (batch_inds[:, None] + np.arange(self.n_steps)[None, :]) % self.buffer_size
            cols = env_indices[:, None]
            ends = np.logical_or(self.dones[rows, cols], self.timeouts[rows, cols])
            k = np.where(ends.any(axis=1), ends.argmax(axis=1), self.n_steps - 1)
            mask = np.arange(self.n_steps)[None, :] <= k[:, None]
            discounts = self.gamma ** mask.sum(axis=1, keepdims=True).astype(np.float32)
            powers = self.gamma ** np.arange(self.n_steps, dtype=np.float32)[None, :]
            rewards = self._normalize_reward(self.rewards[rows, cols], env)
            returns = (rewards * powers * mask).sum(axis=1, keepdims=True)
            end = (batch_inds + k) % self.buffer_size
            dones = (self.dones[end, env_indices][:, None].astype(np.float32)
                     * (1.0 - self.timeouts[end, env_indices][:, None].astype(np.float32)))
        finally:
            self.timeouts[last] = saved
        obs = self._normalize_obs(self.observations[batch_inds, env_indices], env)
        next_obs = self._normalize_obs(self.next_observations[end, env_indices], env)
        return ReplayBufferSamples(
            observations=self.to_torch(cast(np.ndarray, obs)),
            actions=self.to_torch(self.actions[batch_inds, env_indices]),
            next_observations=self.to_torch(cast(np.ndarray, next_obs)),
            dones=self.to_torch(dones),
            rewards=self.to_torch(returns),
            discounts=self.to_torch(discounts),
        )
