"""``ddpg``, ``eddpg``, ``eddpg-motion`` and the strong recipes as controllers: shipped
actor weights, deterministic actions.

With ``checkpoint_seed="all"`` (default) every trained seed is loaded (a seed folder
that is not an agent yet is left out: :class:`agents.seedrun.SeedState`) and an
episode uses seed ``episode_seed % n_seeds``, so a suite's success rate averages over the
training seeds (paired: the same episode always meets the same actor).
"""

from __future__ import annotations

import hashlib
from collections import deque
from functools import lru_cache
from pathlib import Path

import numpy as np

from agents.checkpoint import ACTOR_FILE, LoadedActor, load_checkpoint, shipped_dir
from agents.motion import MotionTracker
from agents.seedrun import SeedState, seed_runs, trained
from bench.env.config import SensorConfig
from bench.env.perception import Perception, obs_size, vector_with
from bench.errors import BenchError

TRAIN_EPISODES = "train_episodes.csv"  # the log a training run leaves (agents.train)


@lru_cache(maxsize=32)
def _load(folder: str, mtime_ns: int, agent: str) -> LoadedActor:
    """Checkpoints are read once per process (the runner builds a controller per episode);
    the file's mtime is part of the key, so a retrained checkpoint is read again."""
    return load_checkpoint(Path(folder), agent)


def _trained_sensor(agent: str, actors: list[LoadedActor]) -> tuple[int, str]:
    """The number of obstacles and the frame the checkpoints were trained to observe (their
    cards' env settings; the defaults where a card names none)."""
    default = SensorConfig()
    seen = set()
    for a in actors:
        env = (a.card.get("hyperparameters") or {}).get("env") or {}
        seen.add((int(env.get("n_closest", default.n_closest)),
                  str(env.get("obs_frame", default.obs_frame))))
    if len(seen) > 1:
        raise BenchError(f"{agent}: the checkpoints were trained to observe differently "
                         f"(n_closest, obs_frame): {sorted(seen)}")
    return seen.pop()


class _ActorController:
    agent = ""
    motion = False  # the checkpoints observe obstacle motion (agents.motion)

    def __init__(self, checkpoint_seed: int | str = "all",
                 checkpoint_dir: str | None = None) -> None:
        folders = self._folders(checkpoint_seed, checkpoint_dir)
        if not folders:
            root = Path(checkpoint_dir) if checkpoint_dir else shipped_dir(self.agent)
            started = [f"{r.name} ({r.state()})" for r in seed_runs(root)
                       if r.state() is not SeedState.TODO]
            raise BenchError(
                f"no {self.agent} checkpoints under {root}"
                + (f" (not trained yet: {', '.join(started)})" if started else "")
                + f"; make one with: bench train --agent {self.agent} --seed 0"
            )
        self.actors: list[LoadedActor] = [
            _load(str(f), (f / ACTOR_FILE).stat().st_mtime_ns
                  if (f / ACTOR_FILE).exists() else 0, self.agent)
            for f in folders]
        self.n_closest, self.obs_frame = _trained_sensor(self.agent, self.actors)
        self.obs_dim, self.folders = obs_size(self.n_closest), folders
        for a in self.actors:  # what each was trained on: its cards' sensor, with motion
            a.expect(self.obs_dim + (2 * self.n_closest if self.motion else 0))
        self.track = MotionTracker(self.n_closest)
        self.actor = self.actors[0]
        self.frames: deque[np.ndarray] = deque(maxlen=1)
        self.reencode = False

    @classmethod
    def _folders(cls, checkpoint_seed: int | str, checkpoint_dir: str | None) -> list[Path]:
        """The checkpoint folders loaded, in order: ``seed<k>`` folders by k (or the root
        itself if it holds one checkpoint), or the one seed asked for."""
        root = Path(checkpoint_dir) if checkpoint_dir else shipped_dir(cls.agent)
        if checkpoint_seed != "all":
            return [root / f"seed{int(checkpoint_seed)}"]
        folders = [r.folder for r in trained(root)]
        return folders or ([root] if (root / ACTOR_FILE).exists() else [])

    @classmethod
    def training_seed_names(cls, checkpoint_seed: int | str = "all",
                            checkpoint_dir: str | None = None, **_: object) -> list[str]:
        """The training seeds this controller loads, in order: an episode with env seed s
        uses ``names[s % len(names)]`` (the report's robustness-over-seeds hook)."""
        return [f.name for f in cls._folders(checkpoint_seed, checkpoint_dir)]

    @classmethod
    def training_runs(cls, checkpoint_dir: str | None = None, **_: object) -> list[Path]:
        """The run folders whose training logs this controller's weights came from (the
        report's training-curve hook; the other parameters do not matter here)."""
        root = Path(checkpoint_dir) if checkpoint_dir else shipped_dir(cls.agent)
        runs = [root] if (root / TRAIN_EPISODES).exists() else sorted(root.glob("seed*"))
        return [r for r in runs if (r / TRAIN_EPISODES).exists()]

    def provenance(self) -> dict[str, str]:
        """SHA-256 of each loaded actor file, keyed by its folder's name (``seed0``...), so
        the record does not depend on where the checkout lives: a resumed run, or a
        reference run compared with, refuses changed weights."""
        return {f.name: hashlib.sha256((f / ACTOR_FILE).read_bytes()).hexdigest()
                for f in self.folders}

    def reset(self, perception: Perception, *, seed: int) -> None:
        # An env that shows another number of obstacles than training did: the vector is
        # built again from the perceived boxes, as training saw it.
        self.reencode = len(perception.vector) != self.obs_dim
        self.actor = self.actors[seed % len(self.actors)]
        # Same stacking as training (agents.wrappers.stack_observations): oldest first,
        # the reset vector repeated to fill the stack.
        k = self.actor.frame_stack
        self.track.reset()
        self.frames = deque([self._frame(perception)] * k, maxlen=k)

    def _frame(self, p: Perception) -> np.ndarray:
        """One step's input, as in training (agents.wrappers.observation_pipeline)."""
        vec = vector_with(p, self.n_closest, self.obs_frame) if self.reencode else p.vector
        if not self.motion:
            return vec
        return np.concatenate([vec, self.track(p.obstacles)])

    def act(self, perception: Perception) -> np.ndarray:
        if perception.t > 0:
            self.frames.append(self._frame(perception))
        return self.actor(np.concatenate(self.frames))


class DDPGController(_ActorController):
    """Gaussian-noise DDPG trained on the clean env (the paper's baseline)."""

    agent = "ddpg"


class EDDPGController(_ActorController):
    """EDDPG: OU noise, prioritized replay, adversarial training (the paper's method)."""

    agent = "eddpg"


class EDDPGMotionController(_ActorController):
    """EDDPG that also sees each closest obstacle's displacement since the last step."""

    agent = "eddpg-motion"
    motion = True


class DDPGStrongController(_ActorController):
    """DDPG at the strong recipe (3-step returns): the competence study's best lever."""

    agent = "ddpg-strong"


class EDDPGStrongController(_ActorController):
    """EDDPG at the strong recipe: EDDPG's enhancements on ``ddpg-strong``'s 3-step returns."""

    agent = "eddpg-strong"
