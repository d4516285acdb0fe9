"""Deterministic evaluation of a policy on fixed validation seeds, clean and attacked.

Validation seeds are disjoint from every suite's episode seeds: suites derive theirs from
small base seeds (see :mod:`bench.harness.suite`), validation uses ``VALIDATION_SEED_BASE + i``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

import bench

VALIDATION_SEED_BASE = 2_000_000_000
PAPER_ATTACK: dict[str, Any] = {"attack": "onpath", "attack_params": {"n_phantoms": 1}}


def validation_seeds(n: int) -> list[int]:
    return [VALIDATION_SEED_BASE + i for i in range(n)]


@dataclass
class EvalResult:
    success: float
    mean_return: float
    mean_steps: float  # over successful episodes (nan if none)
    outcomes: dict[str, int]


def evaluate(policy: Callable[[np.ndarray], np.ndarray], seeds: list[int],
             env_kwargs: dict[str, Any] | None = None, frame_stack: int = 1,
             motion: bool = False) -> EvalResult:
    """Run one episode per seed with ``policy(obs) -> action``."""
    from agents.wrappers import observation_pipeline

    env = observation_pipeline(gym.make(bench.ENV_ID, **(env_kwargs or {})), frame_stack,
                               motion)
    returns, steps_ok = [], []
    outcomes: dict[str, int] = {}
    for s in seeds:
        obs, _ = env.reset(seed=s)
        total, t = 0.0, 0
        while True:
            obs, r, term, trunc, info = env.step(np.asarray(policy(obs), dtype=np.float32))
            total += float(r)
            t += 1
            if term or trunc:
                break
        out = info["outcome"]
        outcomes[out] = outcomes.get(out, 0) + 1
        returns.append(total)
        if out == "success":
            steps_ok.append(t)
    env.close()
    n = len(seeds)
    return EvalResult(outcomes.get("success", 0) / n, float(np.mean(returns)),
                      float(np.mean(steps_ok)) if steps_ok else float("nan"), outcomes)


def validate(policy: Callable[[np.ndarray], np.ndarray], seeds: list[int],
             env_kwargs: dict[str, Any] | None = None, frame_stack: int = 1,
             motion: bool = False) -> tuple[EvalResult, EvalResult]:
    """A checkpoint's validation: the same seeds clean, then under the paper's attack."""
    env_kwargs = dict(env_kwargs or {})
    return (evaluate(policy, seeds, env_kwargs, frame_stack, motion),
            evaluate(policy, seeds, {**env_kwargs, **PAPER_ATTACK}, frame_stack, motion))
