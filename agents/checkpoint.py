"""Actor checkpoints: weights as safetensors (no pickle) plus a JSON card.

A checkpoint folder holds ``actor.safetensors``, ``card.json`` and the training logs
(``train_log.csv``, ``train_episodes.csv``). Loading never unpickles anything.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from torch import nn

from agents.exact import ExactMLP
from bench.errors import BenchError

ACTOR_FILE = "actor.safetensors"
CARD_FILE = "card.json"


def shipped_dir(agent: str) -> Path:
    """``agents/checkpoints/<agent>`` inside the installed package."""
    return Path(str(resources.files("agents"))) / "checkpoints" / agent


def build_actor(obs_dim: int, act_dim: int, net_arch: list[int]) -> nn.Sequential:
    """The actor layout of SB3's TD3/DDPG policy: (Linear, ReLU)* then Linear, Tanh."""
    layers: list[nn.Module] = []
    last = obs_dim
    for width in net_arch:
        layers += [nn.Linear(last, width), nn.ReLU()]
        last = width
    layers += [nn.Linear(last, act_dim), nn.Tanh()]
    return nn.Sequential(*layers)


def save_checkpoint(folder: Path, actor: nn.Module, card: dict[str, Any]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().contiguous() for k, v in actor.state_dict().items()}
    tmp = folder / (ACTOR_FILE + ".tmp")
    save_file(state, str(tmp))
    tmp.replace(folder / ACTOR_FILE)
    (folder / CARD_FILE).write_text(json.dumps(card, indent=2, sort_keys=True) + "\n")


@dataclass
class LoadedActor:
    """A shipped actor: ``net`` is the float32 torch network as trained; calling the
    actor runs its exact fixed-point copy (:mod:`agents.exact`), so an observation gives
    the same action on every CPU."""

    net: nn.Sequential
    card: dict[str, Any]
    folder: Path

    def __post_init__(self) -> None:
        self.exact = ExactMLP.of_torch(self.net)

    @property
    def frame_stack(self) -> int:
        """RL vectors per input, oldest first, as trained (``frame_stack`` of the recipe)."""
        return int(self.card["architecture"].get("frame_stack", 1))

    def expect(self, obs_dim: int) -> None:
        """Refuse (one-line :class:`BenchError`) observations of another size than the
        actor was trained on: ``obs_dim`` per frame, ``frame_stack`` frames."""
        arch, k = self.card["architecture"], self.frame_stack
        if int(arch["obs_dim"]) != obs_dim * k:
            raise BenchError(
                f"checkpoint {self.folder} expects observations of size "
                f"{int(arch['obs_dim']) // k}{f' x {k} frames' if k > 1 else ''}, the env "
                f"gives {obs_dim} (check n_closest / obs settings)")

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.exact(obs)

    def float32(self, obs: np.ndarray) -> np.ndarray:
        """The torch float32 network's action (CPU-dependent in its last bits)."""
        with th.no_grad():
            out = self.net(th.tensor(np.asarray(obs, dtype=np.float32)).reshape(1, -1))
        return out.numpy().reshape(-1).astype(np.float64)


def load_checkpoint(folder: Path, agent: str = "ddpg", obs_dim: int | None = None) -> LoadedActor:
    """Load an actor; every failure is a one-line :class:`BenchError`."""
    folder = Path(folder)
    weights, card_path = folder / ACTOR_FILE, folder / CARD_FILE
    if not weights.is_file() or not card_path.is_file():
        raise BenchError(
            f"no {agent} checkpoint in {folder} (need {ACTOR_FILE} and {CARD_FILE}); "
            f"make one with: bench train --agent {agent} --seed 0 --out {folder}"
        )
    try:
        card = json.loads(card_path.read_text())
        arch = card["architecture"]
        net = build_actor(int(arch["obs_dim"]), int(arch["act_dim"]),
                          [int(w) for w in arch["net_arch"]])
    except (ValueError, KeyError, TypeError) as e:
        raise BenchError(f"checkpoint card {card_path} is corrupt: {e}") from e
    try:
        state = load_file(str(weights))
    except (SafetensorError, OSError, ValueError) as e:
        raise BenchError(f"checkpoint weights {weights} are truncated or corrupt: {e}") from e
    try:
        net.load_state_dict(state, strict=True)
    except RuntimeError as e:
        msg = str(e).splitlines()[0]
        raise BenchError(
            f"checkpoint {weights} does not match its card's architecture: {msg}"
        ) from e
    net.eval()
    actor = LoadedActor(net, card, folder)
    if obs_dim is not None:
        actor.expect(obs_dim)
    return actor
