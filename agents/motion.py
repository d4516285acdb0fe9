"""Obstacle motion in the observation (``obs_motion: true``, the ``eddpg-motion`` agent).

The RL vector gives where the closest perceived obstacles are, not how they move; the
paper's phantom moves with the vehicle while real obstacles stand still (or move slowly),
so motion is what could tell them apart. This appends, for each of the ``n`` closest
perceived boxes, its displacement in the world frame since the previous step: the box's
centre minus the nearest centre among the boxes perceived one step earlier, divided by
``gate`` and clipped to [-1, 1]; 0 when no earlier centre lies within ``gate`` (a box
just come into view) and for padding. No identities are used: the association is what a
tracker on the perceived list could do, nothing the attacker could not also know.

Training (:class:`MotionObservation`) and the controller compute it with the same function
from the same perceived boxes, so a checkpoint acts on what it was trained on. Plain
IEEE arithmetic (no hypot, no BLAS), so the features are the same on every CPU.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

GATE = 1.5  # m, the largest step a box may make and still be the same box


def box_motion(boxes: np.ndarray, previous: np.ndarray, n: int,
               gate: float = GATE) -> np.ndarray:
    """(2n,) float32 displacement features of the first ``n`` of ``boxes`` (nearest first,
    rows [xmin, ymin, xmax, ymax]) against the boxes ``previous`` of the step before."""
    out = np.zeros((n, 2))
    near = np.asarray(boxes, dtype=np.float64)[:n]
    prev = np.asarray(previous, dtype=np.float64)
    if len(near) and len(prev):
        c = 0.5 * (near[:, :2] + near[:, 2:])
        pc = 0.5 * (prev[:, :2] + prev[:, 2:])
        diff = c[:, None, :] - pc[None, :, :]  # (k, m, 2)
        d2 = diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1]
        j = d2.argmin(axis=1)
        rows = np.arange(len(c))
        ok = d2[rows, j] <= gate * gate
        out[: len(c)][ok] = diff[rows, j][ok] / gate
    return np.clip(out, -1.0, 1.0).astype(np.float32).reshape(-1)


class MotionTracker:
    """:func:`box_motion` of each step's boxes against the step before; the first step
    after :meth:`reset` is compared with itself (no motion)."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.previous: np.ndarray | None = None

    def reset(self) -> None:
        self.previous = None

    def __call__(self, boxes: np.ndarray) -> np.ndarray:
        prev = boxes if self.previous is None else self.previous
        self.previous = boxes
        return box_motion(boxes, prev, self.n)


class MotionObservation(gym.ObservationWrapper):
    """Appends the :class:`MotionTracker` features of the env's perceived boxes to its RL
    vector."""

    def __init__(self, env: gym.Env, n: int) -> None:
        super().__init__(env)
        self.track = MotionTracker(n)
        base = env.observation_space
        assert isinstance(base, spaces.Box)
        size = int(base.shape[0]) + 2 * n
        self.observation_space = spaces.Box(-1.0, 1.0, (size,), np.float32)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self.track.reset()
        return super().reset(**kwargs)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        boxes = self.env.unwrapped.perceive().obstacles  # type: ignore[attr-defined]
        return np.concatenate([observation, self.track(boxes)])
