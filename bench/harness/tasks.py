"""Tasks: the unit of work and of resume (controller x attack level x block of episodes).

Every episode builds a fresh controller and derives its env seed from the suite alone
(:func:`bench.harness.suite.episode_seed`), so a row does not depend on which worker,
backend, block or attempt ran it. Both backends run tasks through :func:`run_episodes`.
"""

from __future__ import annotations

import json
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import bench
from bench.harness.controllers import make_controller
from bench.harness.defenses import make_defense
from bench.harness.navmetrics import SAFETY_DISTANCE
from bench.harness.rollout import rollout
from bench.harness.rows import EpisodeRow, RowHead, episode_row, error_row
from bench.harness.seeding import EpisodeSeeding
from bench.harness.suite import ControllerEntry, Level, Suite, episode_seed


@dataclass(frozen=True)
class Task:
    """A block of episodes of one controller at one attack level."""

    id: str  # "<controller>__<level>__b<block>", e.g. "apf__paper__b0003"
    controller: ControllerEntry
    level: Level
    env: dict[str, Any]
    episodes: tuple[tuple[int, int], ...]  # (episode index, env seed)
    timeout_s: float = 300.0
    safety_distance: float = SAFETY_DISTANCE  # m, see bench.harness.navmetrics


def task_id(controller: str, level: str, block: int) -> str:
    return f"{controller}__{level}__b{block:04d}"


def plan(suite: Suite) -> list[Task]:
    """Every task of the suite, in the suite's order."""
    tasks = []
    for c in suite.cells:
        for lv in suite.levels:
            for b, start in enumerate(range(0, suite.episodes, suite.block)):
                eps = tuple((i, episode_seed(suite.seed, i))
                            for i in range(start, min(start + suite.block, suite.episodes)))
                tasks.append(Task(task_id(c.name, lv.label, b), c, lv, suite.level_env(lv), eps,
                                  suite.episode_timeout_s, suite.safety_distance))
    return tasks


@dataclass
class EpisodeResult:
    episode: int
    row: EpisodeRow
    traj: dict[str, np.ndarray] = field(default_factory=dict)
    traceback: str = ""


def row_head(task: Task, episode: int, seed: int) -> RowHead:
    """Who ran this episode: the first columns of its row."""
    lv = task.level
    return RowHead(controller=task.controller.name, level=lv.label, attack=lv.attack,
                   intensity=lv.intensity, episode=episode, seed=seed,
                   defense=task.controller.defense_name)


def failed_episode(task: Task, episode: int, seed: int, message: str,
                   wall_s: float = float("nan")) -> EpisodeResult:
    """The result of an episode that did not finish normally (outcome ``error``)."""
    return EpisodeResult(episode, error_row(row_head(task, episode, seed), message,
                                            wall_s=wall_s))


def _env_for(task: Task, cache: dict[Any, Any]) -> Any:
    """One env per worker at a time, rebuilt only when the level or env changes."""
    key = (task.level.label, json.dumps(task.level.params, sort_keys=True),
           json.dumps(task.env, sort_keys=True))
    if key not in cache:
        cache.clear()
        cache[key] = gym.make(bench.ENV_ID, **task.level.env_kwargs(), **task.env)
    return cache[key]


def run_episodes(task: Task, episodes: tuple[tuple[int, int], ...] | None = None,
                 env_cache: dict[Any, Any] | None = None) -> Iterator[EpisodeResult]:
    """Run the task's episodes (or the given subset), one fresh controller each.

    Anything a controller raises becomes an ``error`` row with the message; the caller
    keeps the traceback.
    """
    env = _env_for(task, env_cache if env_cache is not None else {})
    for episode, seed in episodes if episodes is not None else task.episodes:
        t0 = time.perf_counter()
        try:
            with EpisodeSeeding(seed):
                ctrl = make_controller(task.controller.spec, **task.controller.params)
                d = task.controller.defense
                defense = None if d is None else make_defense(d.spec, **d.params)
                traj = rollout(env, ctrl, seed=seed, defense=defense)
            base = env.unwrapped
            # To the arrival circle, not its centre: the episode ends r_target early.
            shortest = float(base.grid_path().length_from(traj.start) - base.cfg.reward.r_target)
            row = episode_row(row_head(task, episode, seed), traj, shortest_path=shortest,
                              wall_s=time.perf_counter() - t0, vehicle=base.cfg.vehicle,
                              safety_distance=task.safety_distance)
            yield EpisodeResult(episode, row, traj.arrays())
        except Exception as e:
            res = failed_episode(task, episode, seed, f"{type(e).__name__}: {e}",
                                 time.perf_counter() - t0)
            res.traceback = traceback.format_exc()
            yield res


# A backend's two callbacks (bench.harness.backends): ``n`` more episodes of a task done,
# and a task done with all its results.
OnProgress = Callable[[Task, int], None]
OnTask = Callable[[Task, list[EpisodeResult]], None]
