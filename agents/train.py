"""Train DDPG (Gaussian noise, clean env) or EDDPG (OU noise, PER, adversarial training)
with stable-baselines3, evaluate on validation seeds, keep the best weights; every
``save_every`` steps the whole training state is saved, and a stopped run resumes from it
(:mod:`agents.resume`).

Hyperparameters are a typed :class:`agents.config.TrainConfig` from ``agents/<agent>.yaml``
(rl-zoo3 style) and ``--set key=value`` overrides. The command line is :mod:`agents.cli`.
"""

from __future__ import annotations

import copy
import csv
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import DDPG, TD3
from stable_baselines3.common.buffers import NStepReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import VectorizedActionNoise
from stable_baselines3.common.utils import LinearSchedule
from stable_baselines3.common.vec_env import DummyVecEnv
from tqdm import tqdm

import bench
from agents import resume
from agents.checkpoint import build_actor, save_checkpoint
from agents.config import NoiseConfig, TrainConfig, load_config
from agents.eddpg import EDDPG, ETD3, LeanDDPG, LeanTD3
from agents.evaluate import validate, validation_seeds
from agents.exact import ExactMLP
from agents.noise import GaussianNoise, OUNoise
from agents.wrappers import AdversarialMixture, observation_pipeline
from bench.errors import BenchError
from bench.harness.provenance import dirty_code, git_commit, versions

# The mixture of env i of a run with seed S draws its attacks from seed S * this + i.
MIXTURE_SEED_STRIDE = 1000
TRAIN_VERSIONS = ("numpy", "torch", "gymnasium", "stable-baselines3", "aoi-bench")


# ---------------------------------------------------------------------------- config
def make_noise(spec: NoiseConfig, n_envs: int, seed: int) -> Any:
    """SB3's action noise (:mod:`agents.noise`: the same draws, from numpy's global RNG
    until bound to another), so that is seeded here."""
    np.random.seed(seed)  # noqa: NPY002 (SB3 noise uses the legacy global RNG)
    mean, sigma = np.zeros(2), spec.sigma * np.ones(2)
    if spec.type == "normal":
        base: Any = GaussianNoise(mean, sigma)
    elif spec.type == "ou":
        base = OUNoise(mean, sigma, theta=spec.theta, dt=spec.dt)
    else:
        raise BenchError(f"noise type {spec.type!r}; valid: normal, ou")
    return VectorizedActionNoise(base, n_envs) if n_envs > 1 else base


class FreshInfos(list[dict[str, Any]]):
    """A vec env's per-step info list whose deep copy is a new list of the same dicts.
    SB3's ``DummyVecEnv`` deep-copies the infos of every step (a few per cent of a
    training step here); this env's infos are new dicts of copied arrays each step, and
    the vec env overwrites its slots with the next step's, so handing the dicts on is
    as safe as copying them."""

    def __deepcopy__(self, memo: dict[int, Any]) -> list[dict[str, Any]]:
        return list(self)


def make_vec_env(hp: TrainConfig, seed: int) -> DummyVecEnv:
    """The recipe's ``n_envs`` envs (adversarial mixture, observation pipeline, episode
    log) in one ``DummyVecEnv`` seeded from ``seed``."""
    env_kwargs = dict(hp.env)
    adv_cfg = hp.adversarial

    def factory(i: int) -> Any:
        def make() -> gym.Env:
            env: gym.Env = gym.make(bench.ENV_ID, **env_kwargs)
            if adv_cfg is not None:
                env = AdversarialMixture(env, adv_cfg, seed=seed * MIXTURE_SEED_STRIDE + i,
                                         step_scale=hp.n_envs)
            env = observation_pipeline(env, hp.frame_stack, hp.obs_motion)
            return Monitor(resume.EpisodeLog(env), info_keywords=("outcome",))
        return make

    venv = DummyVecEnv([factory(i) for i in range(hp.n_envs)])
    venv.buf_infos = FreshInfos(venv.buf_infos)
    venv.seed(seed)
    return venv


def learning_rate(hp: TrainConfig) -> Any:
    """A constant rate, or a linear decay to ``learning_rate_final`` when that is set."""
    lr, final = hp.learning_rate, hp.learning_rate_final
    if final is None:
        return lr
    if not 0 < final <= lr:
        raise BenchError(f"learning_rate_final={final} must be in (0, learning_rate={lr}]")
    return LinearSchedule(lr, final, end_fraction=1.0)  # SB3's: 1 -> 0 progress left


def make_model(hp: TrainConfig, venv: DummyVecEnv, seed: int, log_dir: Path | None,
               sb3_update: bool = False) -> TD3:
    """The model; ``sb3_update`` runs a ddpg recipe on SB3's own DDPG (or, with ``td3``,
    TD3) class (the same weights as :class:`LeanDDPG` / :class:`LeanTD3`, slower: the
    baseline of ``bench perf --train``)."""
    if hp.tensorboard:
        import importlib.util

        if importlib.util.find_spec("tensorboard") is None:
            raise BenchError("tensorboard: true needs the tensorboard package "
                             "(pip install tensorboard); the CSV logs need nothing")
    kwargs: dict[str, Any] = dict(
        learning_rate=learning_rate(hp),
        buffer_size=hp.buffer_size,
        learning_starts=hp.learning_starts,
        batch_size=hp.batch_size,
        tau=hp.tau,
        gamma=hp.gamma,
        train_freq=hp.train_freq,
        gradient_steps=hp.gradient_steps,
        action_noise=make_noise(hp.noise, hp.n_envs, seed),
        policy_kwargs={"net_arch": list(hp.net_arch),
                       "optimizer_kwargs": dict(hp.optimizer_kwargs)},
        seed=seed,
        device="cpu",
        verbose=0,
        tensorboard_log=str(log_dir) if log_dir and hp.tensorboard else None,
    )
    if hp.n_step > 1:  # each sample carries its discount gamma^k; every update reads it
        kwargs["replay_buffer_class"] = NStepReplayBuffer  # eddpg's per prioritizes it
        kwargs["replay_buffer_kwargs"] = {"n_steps": hp.n_step, "gamma": hp.gamma}
    if sb3_update and hp.algo != "ddpg":
        raise BenchError("sb3_update is for the ddpg recipe (EDDPG's PER update is ours)")
    model: TD3  # SB3's DDPG is a TD3 with one critic, no target noise, no delay
    if hp.algo == "eddpg":
        model = (ETD3 if hp.td3 else EDDPG)("MlpPolicy", venv, per=hp.per,
                                            per_kwargs=asdict(hp.per_kwargs), **kwargs)
    elif hp.td3:
        model = (TD3 if sb3_update else LeanTD3)("MlpPolicy", venv, **kwargs)
    else:
        model = (DDPG if sb3_update else LeanDDPG)("MlpPolicy", venv, **kwargs)
    np.random.seed(seed)  # noqa: NPY002 (the noise stream, after SB3's own seeding)
    return model


# ---------------------------------------------------------------------------- callback
class TrainMonitor(BaseCallback):
    """Progress bar, episode log, periodic validation and best-checkpoint selection."""

    def __init__(self, hp: TrainConfig, out: Path, total: int, progress: bool,
                 run: dict[str, Any] | None = None,
                 state: dict[str, Any] | None = None) -> None:
        super().__init__()
        self.hp, self.out, self.total = hp, out, total
        self.run, self.state = run or {}, state  # the run's fingerprint; a state to resume
        self.save_every = hp.save_every
        self.next_save = hp.save_every
        self.eval_freq, self.seeds = hp.eval.freq, validation_seeds(hp.eval.episodes)
        self.target = {k: v for k, v in asdict(hp.target).items() if v is not None}
        self.stop_on_target = hp.stop_on_target
        self.env_kwargs = dict(hp.env)
        self.frame_stack, self.motion = hp.frame_stack, hp.obs_motion
        self.bar = tqdm(total=total, unit="step", disable=not progress, dynamic_ncols=True,
                        initial=state["step"] if state else 0)
        self.t0, self.cpu0 = time.perf_counter(), time.process_time()
        self.cpu_to_target: float | None = None
        self.cpu_share = 1.0  # of this process's CPU time (1 / K for K seeds batched)
        self.next_eval = self.eval_freq
        self.best_score, self.best_state = -math.inf, None
        self.best_eval: dict[str, Any] = {}
        self.time_to_target: float | None = None
        self.steps_to_target: int | None = None
        self.episodes = 0
        self.on_best: Any = None
        self.resumed: list[int] = []  # the steps this run was resumed at
        out.mkdir(parents=True, exist_ok=True)
        if state is not None:
            self._resume(state["monitor"])
            return
        self.ep_file = (out / "train_episodes.csv").open("w", newline="")
        self.ep_csv = csv.writer(self.ep_file)
        self.ep_csv.writerow(["episode", "step", "return", "length", "outcome", "attacked"])
        self.log_file = (out / "train_log.csv").open("w", newline="")
        self.log_csv = csv.writer(self.log_file)
        self.log_csv.writerow(["step", "wall_s", "cpu_s", "eval_success_clean",
                               "eval_success_attack", "eval_return_clean", "eval_return_attack",
                               "eval_steps_clean", "eval_steps_attack"])

    def _resume(self, m: dict[str, Any]) -> None:
        """The bookkeeping of a saved state; the logs cut back to where it was saved."""
        assert self.state is not None
        self.next_eval, self.next_save = m["next_eval"], m["next_save"]
        self.best_score, self.best_eval = m["best_score"], m["best_eval"]
        self.best_state = self.state["model"]["best_actor"]
        self.time_to_target, self.steps_to_target = m["time_to_target"], m["steps_to_target"]
        self.cpu_to_target, self.episodes = m["cpu_to_target"], m["episodes"]
        self.t0 = time.perf_counter() - m["wall_s"]
        self.cpu0 = time.process_time() - m["cpu_s"]
        self.resumed = [*m["resumed"], self.state["step"]]
        self.ep_file = resume.cut_log(self.out / "train_episodes.csv", m["episodes_bytes"])
        self.log_file = resume.cut_log(self.out / "train_log.csv", m["log_bytes"])
        self.ep_csv, self.log_csv = csv.writer(self.ep_file), csv.writer(self.log_file)

    def _on_training_start(self) -> None:
        if self.state is not None:  # after learn() has set itself up (it resets the noise)
            resume.restore_rngs(self.model, self.state)

    def _on_rollout_start(self) -> None:
        """Between a training step and the next env step: where a state is whole."""
        if not self.save_every or self.num_timesteps < self.next_save:
            return
        while self.next_save <= self.num_timesteps:
            self.next_save += self.save_every
        self.ep_file.flush()
        self.log_file.flush()
        resume.save(self.out, self.model, {
            "next_eval": self.next_eval, "next_save": self.next_save,
            "best_score": self.best_score, "best_eval": self.best_eval,
            "best_state": self.best_state, "time_to_target": self.time_to_target,
            "steps_to_target": self.steps_to_target, "cpu_to_target": self.cpu_to_target,
            "episodes": self.episodes, "wall_s": time.perf_counter() - self.t0,
            "cpu_s": time.process_time() - self.cpu0, "resumed": self.resumed,
            "episodes_bytes": self.ep_file.tell(), "log_bytes": self.log_file.tell()},
            self.run)

    def _on_step(self) -> bool:
        n = self.training_env.num_envs
        self.bar.update(n)
        for info in self.locals.get("infos", []):
            ep = info.get("episode")
            if ep is not None:
                self.episodes += 1
                self.ep_csv.writerow([self.episodes, self.num_timesteps, round(ep["r"], 4),
                                      ep["l"], info.get("outcome", ""),
                                      int(bool(info.get("attacked", False)))])
        if self.num_timesteps >= self.next_eval:
            self.next_eval += self.eval_freq
            return self._evaluate()
        return True

    def policy_fn(self) -> Any:
        """The actor as the harness runs it: its exact fixed-point copy, so the checkpoint
        is chosen by the actions it will give (:mod:`agents.exact`)."""
        return ExactMLP.of_torch(self.model.actor.mu)  # type: ignore[attr-defined]

    def _evaluate(self) -> bool:
        self.model.policy.set_training_mode(False)
        pol = self.policy_fn()
        clean, attack = validate(pol, self.seeds, self.env_kwargs, self.frame_stack,
                                 self.motion)
        self.model.policy.set_training_mode(True)
        wall = time.perf_counter() - self.t0
        cpu = time.process_time() - self.cpu0
        self.log_csv.writerow([self.num_timesteps, round(wall, 2), round(cpu, 2), clean.success,
                               attack.success, round(clean.mean_return, 3),
                               round(attack.mean_return, 3), round(clean.mean_steps, 2),
                               round(attack.mean_steps, 2)])
        self.log_file.flush()
        self.ep_file.flush()
        score = clean.success if "attack" not in self.target else 0.5 * (
            clean.success + attack.success)
        if score > self.best_score:
            self.best_score = score
            self.best_state = copy.deepcopy(self.model.actor.mu.state_dict())  # type: ignore[attr-defined]
            self.best_eval = {"step": self.num_timesteps, "clean": asdict(clean),
                              "attack": asdict(attack)}
            if self.on_best is not None:  # a checkpoint survives an interrupted run
                self.on_best(self)
        self.bar.set_postfix(clean=f"{clean.success:.2f}", attack=f"{attack.success:.2f}")
        reached = all({"clean": clean.success, "attack": attack.success}[k] >= v
                      for k, v in self.target.items())
        if reached and self.target and self.time_to_target is None:
            self.time_to_target, self.steps_to_target = wall, self.num_timesteps
            self.cpu_to_target = (time.process_time() - self.cpu0) * self.cpu_share
            if self.stop_on_target:
                return False
        return True

    def close(self) -> None:
        self.bar.close()
        self.ep_file.close()
        self.log_file.close()


# ---------------------------------------------------------------------------- train
@dataclass
class Run:
    """One seed's training run, set up to learn: its model and envs, its monitor (the
    callback), and the writer of its checkpoint."""

    out: Path
    total: int
    model: TD3
    venv: DummyVecEnv
    mon: TrainMonitor
    state: dict[str, Any] | None  # the saved state it resumes from
    write: Callable[..., dict[str, Any]]


def prepare(agent: str, seed: int, out: Path, steps: int | None = None,
            overrides: list[str] | None = None, progress: bool = True, fresh: bool = False,
            resumable: bool = True, card_extra: dict[str, Any] | None = None) -> Run:
    """A run of ``agent`` with ``seed`` into ``out``, resumed from a state saved there by
    the same run unless ``fresh``; ``resumable`` False saves no state."""
    hp = load_config(agent, overrides)
    total = int(steps if steps is not None else hp.total_timesteps)
    if total <= 0:
        raise BenchError(f"--steps must be > 0, got {total}")
    weights = {k: v for k, v in hp.to_dict().items() if k != "save_every"}
    fp = resume.fingerprint(agent, seed, total, weights)
    if fresh:
        resume.discard(out)
    state = resume.load(out, fp) if resumable and resume.has_state(out) else None
    venv = make_vec_env(hp, seed)
    model = make_model(hp, venv, seed, out)
    mon = TrainMonitor(hp, out, total, progress, fp, state)
    if not resumable:
        mon.save_every = 0
    if state is not None:
        resume.restore_model(model, state)
        print(f"{out}: resuming from step {state['step']:,} of {total:,}", flush=True)
    obs_dim = int(venv.observation_space.shape[0])  # type: ignore[index]
    net_arch = list(hp.net_arch)
    arch = {"obs_dim": obs_dim, "act_dim": 2, "net_arch": net_arch,
            "activation": "relu", "output": "tanh", "frame_stack": mon.frame_stack,
            "obs_motion": hp.obs_motion}

    # The code that trained it: read at the start, not when a checkpoint is written.
    source = {"git_commit": git_commit(), "git_dirty_code": dirty_code(), **(card_extra or {})}

    def write(m: TrainMonitor, final: bool = False, interrupted: bool = False) -> dict[str, Any]:
        actor = build_actor(obs_dim, 2, net_arch)
        actor.load_state_dict(m.best_state)  # type: ignore[arg-type]
        card = make_card(agent, seed, hp, arch, model, m, final)
        card.update(source)
        card["interrupted"] = interrupted
        save_checkpoint(out, actor, card)
        return card

    mon.on_best = write
    return Run(out, total, model, venv, mon, state, write)


def finish(run: Run, interrupted: bool) -> dict[str, Any]:
    """The run's last checkpoint and card (a validation point first if it has none)."""
    try:
        if run.mon.best_state is None:
            run.mon._evaluate()  # at least one validation point, so a checkpoint exists
    finally:
        run.mon.close()
    card = run.write(run.mon, final=True, interrupted=interrupted)
    if not interrupted:
        resume.discard(run.out)  # a complete run needs no state to resume from
    run.venv.close()
    return card


def train(agent: str, seed: int, out: Path, steps: int | None = None,
          overrides: list[str] | None = None, progress: bool = True,
          threads: int = 1, fresh: bool = False) -> dict[str, Any]:
    """Train one agent; write checkpoint, card and logs to ``out``; return the card. A
    training state saved in ``out`` by the same run is resumed (``fresh``: started over)."""
    th.set_num_threads(threads)
    run = prepare(agent, seed, out, steps, overrides, progress, fresh)
    with resume.Interruptible() as stop:
        run.model.learn(total_timesteps=run.total - run.model.num_timesteps, callback=run.mon,
                        progress_bar=False, reset_num_timesteps=run.state is None)
    return finish(run, stop.interrupted)


def make_card(agent: str, seed: int, hp: TrainConfig, arch: dict[str, Any], model: TD3,
              mon: TrainMonitor, final: bool) -> dict[str, Any]:
    """The JSON card shipped beside the weights: what was trained, how, and how well."""
    return {
        "agent": agent,
        "seed": seed,
        "architecture": arch,
        "observation": "bench.env.perception RL vector, already in [-1, 1]; no extra normalization",
        "hyperparameters": hp.to_dict(),
        "complete": final,
        "steps": int(model.num_timesteps),
        "wall_time_s": round(time.perf_counter() - mon.t0, 1),
        "cpu_time_s": round((time.process_time() - mon.cpu0) * mon.cpu_share, 1),
        "resumed_at_steps": mon.resumed,
        "time_to_target_s": mon.time_to_target,
        "cpu_time_to_target_s": mon.cpu_to_target,
        "steps_to_target": mon.steps_to_target,
        "validation": mon.best_eval,
        "validation_seeds": f"{mon.seeds[0]}..{mon.seeds[-1]}",
        "torch_threads": th.get_num_threads(),
        "versions": versions(TRAIN_VERSIONS),
    }
