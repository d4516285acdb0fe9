"""Regenerate ``tests/data/exact_actions.npz``: observations and the actions every shipped
actor gives them (``python tests/make_exact_actions.py``, after a retraining only)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

import bench
from agents.controller import DDPGController, EDDPGController

OUT = Path(__file__).resolve().parent / "data" / "exact_actions.npz"


def observations() -> tuple[np.ndarray, np.ndarray]:
    """240 perception vectors of attacked drives and 60 uniform ones; (N, 17) and the
    two-frame stack (N, 34) the EDDPG actor reads."""
    env = gym.make(bench.ENV_ID, attack="onpath").unwrapped
    vecs = []
    for seed in range(4):
        env.reset(seed=seed)
        for t in range(60):
            vecs.append(env.perceive().vector.copy())
            env.step(np.array([0.5, np.sin(t / 7)], dtype=np.float32))
    rand = np.random.default_rng(7).uniform(-1, 1, (60, 17)).astype(np.float32)
    o17 = np.concatenate([np.array(vecs, dtype=np.float32), rand])
    return o17, np.concatenate([o17, np.roll(o17, 1, axis=0)], axis=1)


def main() -> None:
    o17, o34 = observations()
    out = {"obs17": o17, "obs34": o34}
    for cls in (DDPGController, EDDPGController):
        for i, actor in enumerate(cls().actors):
            obs = o17 if actor.frame_stack == 1 else o34
            out[f"{cls.agent}_seed{i}"] = np.array([actor(x) for x in obs])
    np.savez_compressed(OUT, **out)


if __name__ == "__main__":
    main()
