"""The training loop's speed (``bench perf --train``), named by :mod:`bench.cli.perf`.

Env steps/s and updates/s of our loop (``agents/eddpg.yaml``) against plain SB3 DDPG
defaults, in the same process, one torch thread; and the time to the competence target
recorded in each shipped checkpoint's card.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.common.noise import NormalActionNoise

import bench
from agents.checkpoint import shipped_dir
from agents.config import load_config
from agents.train import make_model, make_vec_env


def train_report(steps: int) -> dict[str, Any]:
    """Env steps/s and updates/s of our training loop vs plain SB3 DDPG defaults."""
    th.set_num_threads(1)
    out: dict[str, Any] = {"torch_threads": 1, "steps": steps}
    hp = load_config("eddpg")
    hp = replace(hp, learning_starts=min(hp.learning_starts, steps // 4))
    venv = make_vec_env(hp, seed=0)
    model = make_model(hp, venv, seed=0, log_dir=None)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    dt = time.perf_counter() - t0
    out["ours"] = {"config": "agents/eddpg.yaml", "env_steps_per_s": round(steps / dt),
                   "updates_per_s": round(model._n_updates / dt)}
    env = gym.make(bench.ENV_ID)
    base = DDPG("MlpPolicy", env, action_noise=NormalActionNoise(np.zeros(2), 0.1 * np.ones(2)),
                seed=0, device="cpu", learning_starts=steps // 4)
    t0 = time.perf_counter()
    base.learn(total_timesteps=steps)
    dt = time.perf_counter() - t0
    out["sb3_defaults"] = {"config": "SB3 DDPG defaults: 1 env, [400, 300], 1 update/step",
                           "env_steps_per_s": round(steps / dt),
                           "updates_per_s": round(base._n_updates / dt)}
    out["speedup_env_steps"] = round(out["ours"]["env_steps_per_s"]
                                     / out["sb3_defaults"]["env_steps_per_s"], 2)
    out["time_to_target_s"] = shipped_times_to_target()
    return out


def shipped_times_to_target() -> dict[str, list[Any]]:
    """Time to the competence target recorded in each shipped checkpoint card.

    CPU time is the one-core figure (the shipped runs trained several seeds side by side,
    so their wall time includes waiting for a core); null = target not reached.
    """
    res: dict[str, list[Any]] = {}
    for agent in ("ddpg", "eddpg"):
        for card in sorted(shipped_dir(agent).glob("seed*/card.json")):
            c = json.loads(card.read_text())
            res.setdefault(agent, []).append(
                {"seed": c["seed"], "steps_to_target": c.get("steps_to_target"),
                 "cpu_time_to_target_s": c.get("cpu_time_to_target_s"),
                 "wall_time_to_target_s": c.get("time_to_target_s"),
                 "cpu_time_s": c.get("cpu_time_s"), "steps": c.get("steps")})
    return res
