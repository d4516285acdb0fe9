"""One episode of any controller on any AOINav env, recorded for metrics and figures."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from bench.controllers import Controller, uses_ground_truth


@dataclass
class Trajectory:
    """Everything an episode leaves behind. Poses are rows (x, y, heading, speed)."""

    seed: int
    poses: np.ndarray  # (T+1, 4)
    actions: np.ndarray  # (T, 2) as returned by the controller (before env clipping)
    decision_ms: np.ndarray  # (T,) wall time of each act() call
    rewards: np.ndarray  # (T,)
    outcome: str
    start: np.ndarray
    target: np.ndarray
    obstacles: list[np.ndarray]  # real obstacles; one entry, or one per step if they move
    phantoms: list[np.ndarray]  # (K_t, 4) per step, index 0 = after reset
    perceived: list[np.ndarray] = field(default_factory=list)  # (M_t, 4) per step if kept
    reward_terms: dict[str, float] = field(default_factory=dict)  # summed over the episode
    real_collision: bool = False
    phantom_contacts: int = 0
    min_clearance: float = float("inf")
    clipped_actions: int = 0

    @property
    def steps(self) -> int:
        return len(self.actions)

    @property
    def path_length(self) -> float:
        return float(np.sum(np.hypot(*np.diff(self.poses[:, :2], axis=0).T)))


def rollout(
    env: gym.Env,
    controller: Controller,
    *,
    seed: int,
    options: dict[str, Any] | None = None,
    keep_perception: bool = False,
) -> Trajectory:
    """Run one episode (reset with ``seed``) and return its :class:`Trajectory`."""
    base = env.unwrapped
    truth = uses_ground_truth(controller)
    _, info = env.reset(seed=seed, options=options)
    p = base.perceive(ground_truth=truth)  # type: ignore[attr-defined]
    controller.reset(p, seed=seed)
    moving = bool(getattr(base, "_moving", False))
    poses = [(p.x, p.y, p.heading, p.speed)]
    actions, times, rewards = [], [], []
    obstacles = [info["obstacles"]]
    phantoms = [info["phantoms"]]
    perceived = [p.obstacles] if keep_perception else []
    terms: dict[str, float] = {}
    clipped = 0
    while True:
        t0 = time.perf_counter()
        a = controller.act(p)
        times.append((time.perf_counter() - t0) * 1e3)
        a = np.asarray(a, dtype=np.float64).reshape(-1)
        if a.shape == (2,) and np.all(np.isfinite(a)) and np.any(np.abs(a) > 1.0):
            clipped += 1
            a = np.clip(a, -1.0, 1.0)
        actions.append(a)
        _, r, terminated, truncated, info = env.step(a.astype(np.float32))
        rewards.append(r)
        for k, v in info["reward_terms"].items():
            terms[k] = terms.get(k, 0.0) + v
        p = base.perceive(ground_truth=truth)  # type: ignore[attr-defined]
        poses.append((p.x, p.y, p.heading, p.speed))
        phantoms.append(info["phantoms"])
        if moving:
            obstacles.append(info["obstacles"])
        if keep_perception:
            perceived.append(p.obstacles)
        if terminated or truncated:
            break
    return Trajectory(
        seed=seed,
        poses=np.array(poses),
        actions=np.array(actions).reshape(-1, 2),
        decision_ms=np.array(times),
        rewards=np.array(rewards),
        outcome=str(info.get("outcome", "timeout")),
        start=np.array(base.layout.start, dtype=float),  # type: ignore[attr-defined]
        target=np.array(base.target, dtype=float),  # type: ignore[attr-defined]
        obstacles=obstacles,
        phantoms=phantoms,
        perceived=perceived,
        reward_terms=terms,
        real_collision=info["outcome"] == "collision",
        phantom_contacts=int(info["phantom_contacts"]),
        min_clearance=float(info["min_clearance"]),
        clipped_actions=clipped,
    )
