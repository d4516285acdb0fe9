"""Typed training configuration: ``agents/<agent>.yaml`` plus ``--set`` overrides.

One dataclass per concern, like :mod:`bench.env.config`. Loading is strict: an unknown key
(at any depth) or a value of the wrong type is a one-line :class:`BenchError` naming the
key, before any training starts. ``--set key=value`` values are YAML scalars
(``--set per=false``, ``--set adversarial.p_attack=0.7``, ``--set net_arch=[128,128]``).
"""

from __future__ import annotations

import dataclasses
import types
from dataclasses import dataclass, field
from importlib import resources
from typing import Any, Union, get_args, get_origin, get_type_hints

import yaml

from agents.wrappers import AdversarialConfig
from bench.env.config import make_config
from bench.errors import BenchError
from bench.validation import is_int, is_number

AGENTS = ("ddpg", "eddpg", "eddpg-motion", "ddpg-strong", "eddpg-strong")  # agents/<name>.yaml
ALGOS = ("ddpg", "eddpg")


@dataclass(frozen=True)
class NoiseConfig:
    type: str = "normal"  # "normal" (Gaussian, ddpg) | "ou" (Ornstein-Uhlenbeck, eddpg)
    sigma: float = 0.15  # action units; for OU the stationary std is sigma / sqrt(2 theta dt)
    theta: float = 0.15  # 1/s, OU mean reversion
    dt: float = 0.5  # s, OU time step (the env's control period)


@dataclass(frozen=True)
class PERConfig:
    alpha: float = 0.6  # priority exponent (0 = uniform replay)
    beta0: float = 0.4  # initial importance-sampling exponent, annealed to 1
    beta_steps: int = 100_000  # sampled transitions over which beta reaches 1
    eps: float = 1e-6  # added to |TD error| so no priority is zero


@dataclass(frozen=True)
class EvalConfig:
    freq: int = 20_000  # env steps between validation points
    episodes: int = 100  # validation seeds per point, clean and attacked each


@dataclass(frozen=True)
class TargetConfig:
    clean: float | None = None  # validation success to reach clean (None: no target)
    attack: float | None = None  # ... and under the paper's attack


@dataclass(frozen=True)
class TrainConfig:
    algo: str = "ddpg"  # "ddpg" | "eddpg"
    total_timesteps: int = 1_000_000  # env steps (all envs together)
    n_envs: int = 4  # DummyVecEnv, one process
    learning_rate: float = 1e-3
    learning_rate_final: float | None = None  # linear decay to this (None: constant)
    buffer_size: int = 200_000  # transitions per env
    learning_starts: int = 5000  # env steps of random actions before updates
    batch_size: int = 256
    tau: float = 0.005  # Polyak factor of the target networks
    gamma: float = 0.99
    train_freq: int = 1  # vec-env steps between updates (= n_envs transitions)
    gradient_steps: int = 2  # updates per train_freq
    net_arch: list[int] = field(default_factory=lambda: [64, 64])
    optimizer_kwargs: dict[str, Any] = field(default_factory=dict)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    frame_stack: int = 1  # RL vectors per state (1 = the paper's single frame)
    obs_motion: bool = False  # append each closest obstacle's displacement (agents.motion)
    td3: bool = False  # TD3's update (agents.eddpg.LeanTD3 / ETD3): twin critics, target
    # smoothing (noise 0.2, clip 0.5) and the actor every 2nd update, SB3's TD3 defaults
    n_step: int = 1  # n-step returns when > 1 (SB3's NStepReplayBuffer; with PER agents.per's)
    per: bool = False  # prioritized replay (eddpg only)
    per_kwargs: PERConfig = field(default_factory=PERConfig)
    adversarial: AdversarialConfig | None = None  # None: clean training
    eval: EvalConfig = field(default_factory=EvalConfig)
    target: TargetConfig = field(default_factory=TargetConfig)
    stop_on_target: bool = False  # stop at the first validation point that meets the target
    tensorboard: bool = False  # SB3 TensorBoard logs too (needs the tensorboard package)
    save_every: int = 100_000  # env steps between saved training states (0: none); a
    # stopped run resumes from its last (agents.resume); never changes the weights
    env: dict[str, Any] = field(default_factory=dict)  # bench.env.config overrides

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _fail(where: str, value: Any, why: str) -> BenchError:
    return BenchError(f"training config {where}={value!r} is invalid: {why}")


def _coerce(tp: Any, value: Any, where: str) -> Any:
    """``value`` as type ``tp`` (the annotation of field ``where``), or a BenchError."""
    origin, args = get_origin(tp), get_args(tp)
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(inner[0], value, where)
    if dataclasses.is_dataclass(tp):
        return build(tp, value, where)  # type: ignore[arg-type]
    if tp is bool:
        if not isinstance(value, bool):
            raise _fail(where, value, "must be true or false")
        return value
    if tp is int:
        if not is_int(value):
            raise _fail(where, value, "must be an integer")
        return value
    if tp is float:
        if not is_number(value):
            raise _fail(where, value, "must be a number")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise _fail(where, value, "must be a string")
        return value
    if origin in (list, tuple):
        if not isinstance(value, list | tuple):
            raise _fail(where, value, "must be a list")
        if origin is tuple and len(args) == 2 and args[1] is not Ellipsis and len(value) != 2:
            raise _fail(where, value, "must be a list of 2 values")
        items = [_coerce(args[0], v, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict or tp is dict:
        if not isinstance(value, dict):
            raise _fail(where, value, "must be a mapping")
        return dict(value)
    return value


def build(cls: type, data: Any, where: str = "") -> Any:
    """An instance of dataclass ``cls`` from a mapping, strictly checked."""
    label = where or cls.__name__
    if not isinstance(data, dict):
        raise _fail(label, data, "must be a mapping")
    hints = get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise BenchError(f"training config{' ' + where if where else ''}: unknown key "
                         f"{unknown[0]!r}; valid: {', '.join(names)}")
    kwargs = {k: _coerce(hints[k], v, f"{where}.{k}" if where else k) for k, v in data.items()}
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as e:
        raise BenchError(f"training config {label}: {e}") from e


def _override(raw: dict[str, Any], item: str) -> None:
    key, sep, text = item.partition("=")
    if not sep or not key:
        raise BenchError(f"--set {item!r}: expected key=value")
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise BenchError(f"--set {item!r}: the value is not a YAML scalar or list") from e
    if isinstance(value, str):  # YAML 1.1 reads 1e-4 as a string; a user means the number
        try:
            value = float(value) if value.strip().lower() not in ("nan", "inf", "-inf",
                                                                  "infinity") else value
        except ValueError:
            pass
    node = raw
    *parents, leaf = key.split(".")
    for p in parents:
        if not isinstance(node.get(p), dict):
            raise BenchError(f"--set {key}: {p!r} is not a table of the training config")
        node = node[p]
    node[leaf] = value


def _merged(base: dict[str, Any], own: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``own``'s keys over it, table by table."""
    out = dict(base)
    for key, value in own.items():
        both = isinstance(value, dict) and isinstance(out.get(key), dict)
        out[key] = _merged(out[key], value) if both else value
    return out


def recipe(agent: str, seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """``agents/<agent>.yaml`` as a table; one that names a ``base`` recipe is that
    recipe with its own keys over it (so a variant states only what it changes)."""
    raw = yaml.safe_load((resources.files("agents") / f"{agent}.yaml").read_text()) or {}
    base = raw.pop("base", None)
    if base is None:
        return raw
    if base not in AGENTS or base in (*seen, agent):
        raise BenchError(f"agents/{agent}.yaml: base {base!r} is not another recipe; "
                         f"valid: {', '.join(a for a in AGENTS if a != agent)}")
    return _merged(recipe(base, (*seen, agent)), raw)


def load_config(agent: str, overrides: list[str] | None = None) -> TrainConfig:
    """The agent's YAML defaults with ``--set`` overrides, as a checked TrainConfig."""
    if agent not in AGENTS:
        raise BenchError(f"unknown agent {agent!r}; valid: {', '.join(AGENTS)}")
    raw = recipe(agent)
    for item in overrides or []:
        _override(raw, item)
    cfg: TrainConfig = build(TrainConfig, raw)
    validate(cfg)
    return cfg


def validate(cfg: TrainConfig) -> None:
    """Ranges and cross-field rules the types alone do not catch."""
    checks = [
        (cfg.algo in ALGOS, "algo", cfg.algo, f"valid: {', '.join(ALGOS)}"),
        (cfg.total_timesteps > 0, "total_timesteps", cfg.total_timesteps, "must be > 0"),
        (cfg.n_envs >= 1, "n_envs", cfg.n_envs, "must be >= 1"),
        (cfg.learning_rate > 0, "learning_rate", cfg.learning_rate, "must be > 0"),
        (cfg.learning_rate_final is None or 0 < cfg.learning_rate_final <= cfg.learning_rate,
         "learning_rate_final", cfg.learning_rate_final, "must be in (0, learning_rate]"),
        (cfg.batch_size >= 1, "batch_size", cfg.batch_size, "must be >= 1"),
        (cfg.buffer_size >= cfg.batch_size, "buffer_size", cfg.buffer_size,
         "must be >= batch_size"),
        (0 < cfg.tau <= 1, "tau", cfg.tau, "must be in (0, 1]"),
        (0 < cfg.gamma <= 1, "gamma", cfg.gamma, "must be in (0, 1]"),
        (len(cfg.net_arch) >= 1 and min(cfg.net_arch) >= 1, "net_arch", cfg.net_arch,
         "must be a non-empty list of layer widths >= 1"),
        (cfg.noise.type in ("normal", "ou"), "noise.type", cfg.noise.type, "valid: normal, ou"),
        (cfg.noise.sigma >= 0, "noise.sigma", cfg.noise.sigma, "must be >= 0"),
        (cfg.frame_stack >= 1, "frame_stack", cfg.frame_stack, "must be >= 1"),
        (not cfg.per or cfg.algo == "eddpg", "per", cfg.per, "prioritized replay is eddpg's"),
        (cfg.n_step >= 1, "n_step", cfg.n_step, "must be an integer >= 1 (steps)"),
        (cfg.save_every >= 0, "save_every", cfg.save_every,
         "must be an integer >= 0 (env steps; 0: no saved state)"),
        (cfg.eval.freq >= 1 and cfg.eval.episodes >= 1, "eval", cfg.eval, "need freq, "
         "episodes >= 1"),
    ]
    for ok, name, value, why in checks:
        if not ok:
            raise _fail(name, value, why)
    try:
        make_config(**cfg.env)
    except (ValueError, TypeError) as e:
        raise BenchError(f"training config env: {e}") from e
