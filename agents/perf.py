"""The training loop's speed (``bench perf --train``), named by :mod:`bench.cli.perf`.

Each lever is one short training run in this process (one torch thread unless the lever
says otherwise), timed in CPU seconds after ``learning_starts``, so the ratios are
measured side by side on the same machine. The baseline ``sb3_update`` is the shipped
``ddpg`` recipe run by SB3's own DDPG class (how it trained before the lean update);
``shipped`` is the same recipe on :class:`agents.eddpg.LeanDDPG` (the same weights);
``sb3_defaults`` is plain SB3 DDPG; ``batched_5`` is five seeds of the shipped recipe in one
process (:mod:`agents.batched`), its rate every seed's steps per CPU second (``batched_3``
and ``batched_10``: three and ten). A lever changes one thing and names it. A throughput
ratio is not the whole story for a lever that changes the updates per transition: its
competence at the budget is study ``recipe`` (``paper/README.md``).
"""

from __future__ import annotations

import json
import time
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.common.noise import NormalActionNoise

import bench
from agents import train as T
from agents.checkpoint import shipped_dir
from agents.config import load_config
from bench.errors import BenchError

EIGHT = ("n_envs=8", "buffer_size=100000")  # 2 updates per 8 env steps (eddpg-motion's)


class Lever(NamedTuple):
    """One training configuration timed by ``bench perf --train``."""

    agent: str
    set: tuple[str, ...] = ()  # --set overrides of the agent's recipe
    sb3_update: bool = False   # SB3's own DDPG class instead of LeanDDPG
    threads: int = 1           # torch threads
    updates: bool = True       # False: rollouts only (gradient_steps 0)
    compile: bool = False      # torch.compile each actor and critic network (inductor)
    batched: int = 0           # K > 0: K seeds in one process, networks stacked (agents.batched)


LEVERS: dict[str, Lever] = {
    "sb3_update": Lever("ddpg", sb3_update=True),
    "shipped": Lever("ddpg"),
    "8_envs": Lever("ddpg", EIGHT),
    "gradient_steps_1": Lever("ddpg", ("gradient_steps=1",)),
    "batch_512_gradient_steps_1": Lever("ddpg", ("gradient_steps=1", "batch_size=512")),
    "2_threads": Lever("ddpg", threads=2),
    "torch_compile": Lever("ddpg", compile=True),
    "rollout_only": Lever("ddpg", updates=False),
    "batched_3": Lever("ddpg", batched=3),
    "batched_5": Lever("ddpg", batched=5),
    "batched_10": Lever("ddpg", batched=10),   # how batched mode's gain grows with K
    "eddpg_shipped": Lever("eddpg"),
    "eddpg_8_envs": Lever("eddpg", EIGHT),
    "n_step_3": Lever("ddpg", ("n_step=3",)),              # study competence's n-step
    "wide_256": Lever("ddpg", ("net_arch=[256, 256]",)),   # study competence's wide
}
BASELINE = "sb3_update"
SB3_DEFAULTS = "sb3_defaults"  # plain SB3 DDPG, not a Lever: another env count and nets


def _compile_networks(model: Any) -> None:
    """Every network the update and the rollout call, as ``torch.compile`` modules (the
    parameters, and so the optimizers, stay the same tensors)."""
    for actor in (model.actor, model.actor_target):
        actor.mu = th.compile(actor.mu)
    for critic in (model.critic, model.critic_target):
        critic.q_networks[0] = th.compile(critic.q_networks[0])


def lever_speed(lever: Lever, steps: int, extra: tuple[str, ...] = ()) -> dict[str, Any]:
    """Env steps/s and updates/s of ``steps`` training steps after a warm-up of rollouts
    and one train call (which also compiles, for the compile lever)."""
    th.set_num_threads(lever.threads)
    warm = max(steps // 8, 500)
    hp = load_config(lever.agent, [f"learning_starts={warm}", *lever.set, *extra])
    if lever.batched:
        return _batched_speed(hp, lever.batched, warm, steps)
    model = T.make_model(hp, T.make_vec_env(hp, seed=0), seed=0, log_dir=None,
                         sb3_update=lever.sb3_update)
    if lever.compile:
        _compile_networks(model)
    model.learn(total_timesteps=warm)
    if lever.updates:
        model.train(gradient_steps=max(hp.gradient_steps, 1), batch_size=hp.batch_size)
    else:
        model.gradient_steps = 0
    n0, t0 = model._n_updates, time.process_time()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    dt = time.process_time() - t0
    th.set_num_threads(1)
    return {"env_steps_per_s": round(steps / dt), "updates_per_s": round(
        (model._n_updates - n0) / dt), "updates_per_transition": round(
        (model._n_updates - n0) / steps, 3)}


def _batched_speed(hp: Any, k: int, warm: int, steps: int) -> dict[str, Any]:
    """K seeds of ``hp`` in this process: every seed's env steps per CPU second, so the
    ratio to ``shipped`` is the gain per core (each seed ``steps`` steps)."""
    from agents.batched import SeedRNG, StackedUpdate, learn_batched

    models, rngs = [], []
    for seed in range(k):
        models.append(T.make_model(hp, T.make_vec_env(hp, seed), seed, log_dir=None))
        rngs.append(SeedRNG())
        with rngs[-1]:
            models[-1].learn(total_timesteps=warm)
    update = StackedUpdate(models, rngs)
    update.train(max(hp.gradient_steps, 1), hp.batch_size)
    n0, t0 = sum(m._n_updates for m in models), time.process_time()
    learn_batched(models, rngs, steps, reset=False, update=update)
    dt = time.process_time() - t0
    n = sum(m._n_updates for m in models) - n0
    return {"env_steps_per_s": round(k * steps / dt), "updates_per_s": round(n / dt),
            "updates_per_transition": round(n / (k * steps), 3), "seeds": k}


def pick_levers(names: list[str] | None) -> list[str]:
    """The levers to time, in :data:`LEVERS`' order, the baseline always among them
    (``None``: all, and plain SB3 defaults); an unknown name is an error listing the valid."""
    valid = [*LEVERS, SB3_DEFAULTS]
    if names is None:
        return valid
    unknown = sorted(set(names) - set(valid))
    if unknown:
        raise BenchError(f"unknown lever(s) {', '.join(unknown)}; valid: {', '.join(valid)}")
    return [n for n in valid if n in names or n == BASELINE]


def train_report(steps: int, levers: list[str] | None = None, repeats: int = 1
                 ) -> dict[str, Any]:
    """Each picked lever's speed (:func:`pick_levers`) and its ratio to ``sb3_update``,
    measured in this run, plus plain SB3 DDPG defaults when picked. ``repeats`` > 1 times
    the levers that many rounds, in turn (a drift of the machine's speed then reaches every
    lever alike): a lever's rate is its median over the rounds, ``*_runs`` each round's
    rate and its ratio to the baseline of that round."""
    if repeats < 1:
        raise BenchError(f"--train-repeats must be >= 1, got {repeats}")
    picked = pick_levers(levers)
    out: dict[str, Any] = {"steps": steps, "cpu": "process time, after learning_starts",
                           "repeats": repeats}
    names = [n for n in picked if n != SB3_DEFAULTS]
    runs: dict[str, list[dict[str, Any]]] = {n: [] for n in names}
    for _ in range(repeats):
        for name in names:
            runs[name].append(lever_speed(LEVERS[name], steps))
    timed: dict[str, Any] = {}
    for name in names:
        lever, got = LEVERS[name], runs[name]
        rate = [r["env_steps_per_s"] for r in got]
        timed[name] = {"agent": lever.agent, "set": list(lever.set),
                       "sb3_update": lever.sb3_update, "torch_threads": lever.threads,
                       "torch_compile": lever.compile, **got[0],
                       "env_steps_per_s": round(float(np.median(rate))),
                       "updates_per_s": round(float(np.median([r["updates_per_s"]
                                                               for r in got])))}
        if repeats > 1:
            timed[name]["env_steps_per_s_runs"] = rate
            timed[name]["speedup_runs"] = [
                round(r / b["env_steps_per_s"], 2) for r, b in zip(rate, runs[BASELINE],
                                                                     strict=True)]
    base = timed[BASELINE]["env_steps_per_s"]
    for r in timed.values():
        r["speedup"] = round(r["env_steps_per_s"] / base, 2)
    out["levers"] = timed
    if SB3_DEFAULTS in picked:
        out[SB3_DEFAULTS] = _sb3_defaults(steps, base)
    out["time_to_target_s"] = shipped_times_to_target()
    return out


def _sb3_defaults(steps: int, base: float) -> dict[str, Any]:
    """Plain SB3 DDPG at its defaults, for scale: the loop before any of the levers."""
    th.set_num_threads(1)
    env = gym.make(bench.ENV_ID)
    plain = DDPG("MlpPolicy", env, action_noise=NormalActionNoise(np.zeros(2), 0.1 * np.ones(2)),
               seed=0, device="cpu", learning_starts=steps // 8)
    plain.learn(total_timesteps=steps // 8)
    n = max(steps // 4, 1)  # a rate: a quarter of the steps is enough for the slowest loop
    t0 = time.process_time()
    plain.learn(total_timesteps=n, reset_num_timesteps=False)
    dt = time.process_time() - t0
    return {"config": "SB3 DDPG defaults: 1 env, [400, 300], 1 update/step",
            "env_steps_per_s": round(n / dt), "speedup": round(n / dt / base, 2)}


def shipped_times_to_target() -> dict[str, list[Any]]:
    """Time to the competence target recorded in each shipped checkpoint card.

    CPU time is the one-core figure (the shipped runs trained several seeds side by side,
    so their wall time includes waiting for a core); null = target not reached. Cards of
    different machines are not comparable in seconds: compare steps, or the levers above.
    """
    res: dict[str, list[Any]] = {}
    for agent in ("ddpg", "eddpg", "eddpg-motion"):
        for card in sorted(shipped_dir(agent).glob("seed*/card.json")):
            c = json.loads(card.read_text())
            res.setdefault(agent, []).append(
                {"seed": c["seed"], "steps_to_target": c.get("steps_to_target"),
                 "cpu_time_to_target_s": c.get("cpu_time_to_target_s"),
                 "wall_time_to_target_s": c.get("time_to_target_s"),
                 "cpu_time_s": c.get("cpu_time_s"), "steps": c.get("steps"),
                 "n_envs": c.get("hyperparameters", {}).get("n_envs")})
    return res
