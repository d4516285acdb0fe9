"""``bench perf``: speed of the env, the controllers and the training loop.

Every figure is measured in the same process run, so ratios between them are meaningful;
absolute numbers depend on the machine (reported in the JSON's ``host``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from typing import Any

import gymnasium as gym
import numpy as np

import bench


def env_steps_per_s(seconds: float = 2.0, seed: int = 0, **env_kwargs: Any) -> float:
    """Steps/s of one env through ``gymnasium.make`` with uniform random actions.

    Episode resets are included (they are part of the work of any rollout).
    """
    env = gym.make(bench.ENV_ID, **env_kwargs)
    env.reset(seed=seed)
    acts = np.random.default_rng(seed).uniform(-1, 1, (4096, 2)).astype(np.float32)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for a in acts[:512]:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        n += 512
    return n / (time.perf_counter() - t0)


def env_report(seconds: float) -> dict[str, Any]:
    out: dict[str, Any] = {
        "env_steps_per_s": round(env_steps_per_s(seconds)),
        "env_steps_per_s_attack": round(env_steps_per_s(seconds, attack="onpath")),
        "env_steps_per_s_by_obstacles": {},
    }
    for n in (10, 40, 160):
        out["env_steps_per_s_by_obstacles"][str(n)] = round(
            env_steps_per_s(seconds, n_obstacles=n, corridor_halfwidth=max(12.0, n / 4)))
    return out


def train_report(steps: int) -> dict[str, Any]:
    """Env steps/s and updates/s of our training loop vs plain SB3 DDPG defaults."""
    import torch as th
    from stable_baselines3 import DDPG
    from stable_baselines3.common.noise import NormalActionNoise

    from agents.train import load_hparams, make_model, make_vec_env

    th.set_num_threads(1)
    out: dict[str, Any] = {"torch_threads": 1, "steps": steps}
    hp = load_hparams("eddpg")
    hp["learning_starts"] = min(int(hp["learning_starts"]), steps // 4)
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
    from agents.checkpoint import shipped_dir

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


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--seconds", type=float, default=2.0, help="time per env measurement")
    parser.add_argument("--controllers", default="apf,rrtstar,oracle,blind,ddpg,eddpg",
                        help="controllers to time (comma list; empty for none)")
    parser.add_argument("--episodes", type=int, default=5, help="episodes per controller")
    parser.add_argument("--train", action="store_true", help="also measure the training loop")
    parser.add_argument("--train-steps", type=int, default=20000)


def main(args: argparse.Namespace) -> int:
    from bench.errors import BenchError

    if args.seconds <= 0 or args.episodes <= 0:
        raise BenchError("--seconds and --episodes must be > 0")
    report: dict[str, Any] = {"host": platform.node(), "cpu_count": os.cpu_count(),
                              "python": platform.python_version()}
    report.update(env_report(args.seconds))
    names = [n for n in args.controllers.split(",") if n]
    if names:
        from bench.perf_controllers import controller_latency

        report["controller_ms_per_step"] = controller_latency(names, args.episodes, seed=0)
    if args.train:
        report["train"] = train_report(args.train_steps)
    if args.json:
        print(json.dumps(report))
    else:
        print(json.dumps(report, indent=2))
    return 0
