"""Training that survives a stop: a run's whole state, saved at a period and read back
without unpickling anything (``torch.load(weights_only=True)``, ``np.load`` with
``allow_pickle=False``, JSON).

What a resumed run needs to take the step the stopped run would have taken:

- ``model-<step>.pt``: policy weights, target networks, both optimizers, the best actor so
  far and torch's RNG (TD3's target-policy noise);
- ``buffer-<step>.npz``: the replay buffer's filled rows, and with PER its sum tree;
- ``state.json``: the counters, numpy's global RNG (SB3's action noise and uniform replay
  draw from it), the action space's RNG (warm-up actions), PER's RNG, the OU noise, the
  validation bookkeeping, the logs' lengths, and each env's episode so far: the RNG
  states its reset drew from and the actions since (:class:`EpisodeLog`). No env is
  serialized: it is rebuilt by resetting it from those states and replaying the actions,
  since the env is deterministic given its RNG and its actions.

``state.json`` is replaced last (``os.replace``), so a stop while saving leaves the
previous state whole. A state is saved for one run: its agent, seed, budget and
hyperparameters are checked before resuming.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
from pathlib import Path
from typing import Any, TypeVar

import gymnasium as gym
import numpy as np
import torch as th

from agents.per import PrioritizedReplayBuffer
from agents.wrappers import AdversarialMixture
from bench.errors import BenchError

RESUME_DIR = "resume"  # inside the run folder; removed once the run completes
STATE_FILE = "state.json"
STATE_VERSION = 1
W = TypeVar("W", bound=gym.Wrapper)
BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones",
                 "timeouts")


class EpisodeLog(gym.Wrapper):
    """Records what rebuilds this env's current episode: the RNG states its reset drew
    from (the env's and the attack mixture's), the reset's arguments and the actions
    since."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.start: dict[str, Any] = {}
        self.actions: list[Any] = []

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        mix = _wrapper(self.env, AdversarialMixture)
        self.start = {
            "seed": kwargs.get("seed"),
            "np_random": self.env.unwrapped.np_random.bit_generator.state,
            "mixture": None if mix is None else {"rng": mix.rng.bit_generator.state,
                                                 "steps": mix.steps},
        }
        self.actions = []
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> Any:
        self.actions.append(np.asarray(action).tolist())
        return self.env.step(action)


def _wrapper(env: gym.Env, kind: type[W]) -> W | None:
    """The wrapper of type ``kind`` in ``env``'s chain, or None."""
    e: Any = env
    while isinstance(e, gym.Wrapper):
        if isinstance(e, kind):
            return e
        e = e.env
    return None


def rebuild(env: gym.Env, start: dict[str, Any], actions: list[Any], dtype: str) -> Any:
    """Reset ``env`` (a training env, :class:`EpisodeLog` inside it) from the recorded
    RNG states and replay the actions; its last observation. Through the outermost
    wrapper, so that every wrapper (the episode monitor's return too) is where it was."""
    env.unwrapped.np_random.bit_generator.state = start["np_random"]
    mix = _wrapper(env, AdversarialMixture)
    if mix is not None and start["mixture"] is not None:
        mix.rng.bit_generator.state = start["mixture"]["rng"]
        mix.steps = start["mixture"]["steps"]
    seed = start["seed"]
    obs, _ = env.reset(**({} if seed is None else {"seed": seed}))
    for a in actions:
        obs, *_ = env.step(np.asarray(a, dtype=dtype))
    return obs


def _log_of(env: gym.Env) -> EpisodeLog:
    log = _wrapper(env, EpisodeLog)
    if log is None:
        raise BenchError("the training env has no EpisodeLog wrapper to resume from")
    return log


def fingerprint(agent: str, seed: int, total: int, hp: dict[str, Any]) -> dict[str, Any]:
    """What a saved state must match to be resumed: the same run (as JSON reads it back)."""
    return json.loads(json.dumps({"agent": agent, "seed": seed, "total_timesteps": total,
                                  "hyperparameters": hp}))


def has_state(out: Path) -> bool:
    return (out / RESUME_DIR / STATE_FILE).exists()


def discard(out: Path) -> None:
    """Remove a run's saved state (the run completed, or is started over)."""
    shutil.rmtree(out / RESUME_DIR, ignore_errors=True)


# ---------------------------------------------------------------------------- save
def save(out: Path, model: Any, monitor: dict[str, Any], run: dict[str, Any]) -> None:
    """Write the state of ``model`` (an SB3 off-policy algorithm between a training step
    and the next rollout) and of its env; ``monitor`` is the callback's bookkeeping."""
    folder = out / RESUME_DIR
    folder.mkdir(parents=True, exist_ok=True)
    step = int(model.num_timesteps)
    pol = model.policy
    th.save({"policy": pol.state_dict(), "actor_optimizer": pol.actor.optimizer.state_dict(),
             "critic_optimizer": pol.critic.optimizer.state_dict(),
             "best_actor": monitor.pop("best_state"), "torch_rng": th.get_rng_state()},
            folder / f"model-{step}.pt")
    rb = model.replay_buffer
    rows = rb.buffer_size if rb.full else rb.pos
    arrays = {k: getattr(rb, k)[:rows] for k in BUFFER_ARRAYS if hasattr(rb, k)}
    if isinstance(rb, PrioritizedReplayBuffer):
        arrays["sum_tree"] = rb.tree.tree
    np.savez(folder / f"buffer-{step}.npz", **arrays)
    mt: Any = np.random.get_state()  # noqa: NPY002 (SB3 draws from the legacy global RNG)
    noise = model.action_noise
    envs = model.get_env().envs
    logs = [_log_of(e) for e in envs]
    state = {
        "version": STATE_VERSION,
        "run": run,
        "step": step,
        "n_updates": int(model._n_updates),
        "episode_num": int(model._episode_num),
        "last_episode_starts": np.asarray(model._last_episode_starts).tolist(),
        "buffer": {"pos": int(rb.pos), "full": bool(rb.full),
                   "per": _per_state(rb) if isinstance(rb, PrioritizedReplayBuffer) else None},
        "numpy_rng": [mt[0], np.asarray(mt[1]).tolist(), *mt[2:]],
        "python_rng": _jsonable(random.getstate()),
        "action_space_rng": model.action_space.np_random.bit_generator.state,
        "noise": _noise_state(noise),
        "envs": [{"start": log.start, "actions": log.actions} for log in logs],
        "monitor": monitor,
    }
    tmp = folder / (STATE_FILE + ".tmp")
    tmp.write_text(json.dumps(state))
    os.replace(tmp, folder / STATE_FILE)  # the state is now this step's
    for f in folder.iterdir():  # earlier steps' files
        if f.suffix in (".pt", ".npz") and f.stem.split("-")[-1] != str(step):
            f.unlink()


def _per_state(rb: PrioritizedReplayBuffer) -> dict[str, Any]:
    return {"max_priority": rb.max_priority, "sampled": rb.sampled,
            "rng": rb.rng.bit_generator.state}


def _noise_state(noise: Any) -> list[Any] | None:
    """The OU noises' last values (Gaussian noise keeps no state), one per env."""
    if noise is None:
        return None
    parts = getattr(noise, "noises", [noise])
    return [np.asarray(n.noise_prev).tolist() if hasattr(n, "noise_prev") else None
            for n in parts]


def _jsonable(x: Any) -> Any:
    return [_jsonable(v) for v in x] if isinstance(x, tuple | list) else x


def _tupled(x: Any) -> Any:
    return tuple(_tupled(v) for v in x) if isinstance(x, list) else x


# ---------------------------------------------------------------------------- load
def load(out: Path, run: dict[str, Any]) -> dict[str, Any]:
    """The saved state of ``out``, checked against ``run`` (:func:`fingerprint`)."""
    folder = out / RESUME_DIR
    try:
        state = json.loads((folder / STATE_FILE).read_text())
    except (OSError, ValueError) as e:
        raise BenchError(f"{folder / STATE_FILE}: cannot read the training state ({e}); "
                         "--force starts the run over") from None
    if state.get("version") != STATE_VERSION:
        raise BenchError(f"{folder / STATE_FILE}: state version {state.get('version')!r}, "
                         f"this code reads {STATE_VERSION}; --force starts the run over")
    if state.get("run") != run:
        saved = state.get("run") or {}
        diff = sorted(k for k in set(saved) | set(run) if saved.get(k) != run.get(k))
        raise BenchError(f"{out} holds the training state of another run ({', '.join(diff)} "
                         "differ); --force starts the run over, or train into another --out")
    step = state["step"]
    state["model"] = th.load(folder / f"model-{step}.pt", weights_only=True)
    with np.load(folder / f"buffer-{step}.npz", allow_pickle=False) as z:
        state["arrays"] = {k: z[k] for k in z.files}
    return state


def restore_model(model: Any, state: dict[str, Any]) -> None:
    """Weights, optimizers, replay buffer, counters and the envs (rebuilt by replay), so
    that ``learn(..., reset_num_timesteps=False)`` goes on from the saved step; the RNGs
    follow in :func:`restore_rngs`, once ``learn`` has set itself up."""
    m = state["model"]
    pol = model.policy
    pol.load_state_dict(m["policy"])
    pol.actor.optimizer.load_state_dict(m["actor_optimizer"])
    pol.critic.optimizer.load_state_dict(m["critic_optimizer"])
    rb, arrays = model.replay_buffer, state["arrays"]
    for k in BUFFER_ARRAYS:
        if k in arrays:
            getattr(rb, k)[: len(arrays[k])] = arrays[k]
    b = state["buffer"]
    rb.pos, rb.full = b["pos"], b["full"]
    if isinstance(rb, PrioritizedReplayBuffer):
        rb.tree.tree[:] = arrays["sum_tree"]
        rb.max_priority, rb.sampled = b["per"]["max_priority"], b["per"]["sampled"]
        rb.rng.bit_generator.state = b["per"]["rng"]
    model.num_timesteps = state["step"]
    model._n_updates = state["n_updates"]
    model._episode_num = state["episode_num"]
    venv = model.get_env()
    dtype = str(venv.action_space.dtype)
    obs = [rebuild(e, s["start"], s["actions"], dtype)
           for e, s in zip(venv.envs, state["envs"], strict=True)]
    model._last_obs = np.stack(obs).astype(venv.observation_space.dtype)
    model._last_episode_starts = np.asarray(state["last_episode_starts"], dtype=bool)
    venv._reset_seeds()  # the first reset's seeds were used by the run that was stopped
    venv._reset_options()


def restore_rngs(model: Any, state: dict[str, Any]) -> None:
    """numpy's global RNG, torch's, Python's, the action space's and the OU noise."""
    name, keys, pos, has_gauss, cached = state["numpy_rng"]
    np.random.set_state((name, np.asarray(keys, dtype=np.uint32), pos, has_gauss, cached))  # noqa: NPY002
    th.set_rng_state(state["model"]["torch_rng"])
    random.setstate(_tupled(state["python_rng"]))
    model.action_space.np_random.bit_generator.state = state["action_space_rng"]
    noise = model.action_noise
    if noise is not None and state["noise"] is not None:
        for n, prev in zip(getattr(noise, "noises", [noise]), state["noise"], strict=True):
            if prev is not None:
                n.noise_prev = np.asarray(prev, dtype=np.asarray(n.noise_prev).dtype)


# ---------------------------------------------------------------------------- stops
class Interruptible:
    """``with Interruptible() as stop:`` turns Ctrl-C and SIGTERM into ``stop.interrupted``
    (the best checkpoint so far is kept)."""

    interrupted = False

    def __enter__(self) -> Interruptible:
        self._previous = signal.signal(signal.SIGTERM, _raise_interrupt)
        return self

    def __exit__(self, kind: Any, *exc: Any) -> bool:
        signal.signal(signal.SIGTERM, self._previous)
        self.interrupted = kind is not None and issubclass(kind, KeyboardInterrupt)
        return self.interrupted


def cut_log(path: Path, size: int) -> Any:
    """``path`` opened for appending after its first ``size`` bytes (the rest dropped)."""
    f = path.open("r+", newline="")
    f.truncate(size)
    f.seek(size)
    return f


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt
