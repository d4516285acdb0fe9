"""SB3's two action noises, drawing from a generator they are given.

SB3's ``NormalActionNoise`` and ``OrnsteinUhlenbeckActionNoise`` draw from numpy's global
generator; these are the same noises (the same formula, the same draws) from ``rng``, a
legacy ``np.random.RandomState``, or from the global generator while ``rng`` is None (a
single-seed run: SB3's own behaviour). Batched mode (:mod:`agents.batched`) gives each
seed's noise that seed's generator, so K seeds in one process draw their own streams
without swapping the global one at every step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise


def _source(rng: np.random.RandomState | None) -> Any:
    return np.random if rng is None else rng  # the module draws from the global generator


class GaussianNoise(NormalActionNoise):
    """SB3's ``NormalActionNoise`` drawn from ``rng`` (None: numpy's global generator)."""

    rng: np.random.RandomState | None = None

    def __call__(self) -> np.ndarray:
        return _source(self.rng).normal(self._mu, self._sigma).astype(self._dtype)


class OUNoise(OrnsteinUhlenbeckActionNoise):
    """SB3's ``OrnsteinUhlenbeckActionNoise`` drawn from ``rng`` (None: the global one)."""

    rng: np.random.RandomState | None = None

    def __call__(self) -> np.ndarray:
        noise = (self.noise_prev + self._theta * (self._mu - self.noise_prev) * self._dt
                 + self._sigma * np.sqrt(self._dt)
                 * _source(self.rng).normal(size=self._mu.shape))
        self.noise_prev = noise
        return noise.astype(self._dtype)


def bind(noise: Any, rng: np.random.RandomState | None) -> None:
    """Draw ``noise`` (one noise, or SB3's ``VectorizedActionNoise`` of them) from ``rng``
    (None: back to numpy's global generator); no noise, nothing to bind."""
    for part in getattr(noise, "noises", [] if noise is None else [noise]):
        if not isinstance(part, GaussianNoise | OUNoise):
            raise TypeError(f"{type(part).__name__} draws from the global generator only")
        part.rng = rng
