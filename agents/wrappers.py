"""Adversarial training (paper Sec. III): episodes from a mixture of clean and attacked envs.

At each reset the wrapper draws, from its own seeded generator, whether this episode is
attacked and the attack's intensity (phantom count, size, lookahead), then installs that
attack on the wrapped AOINav env. The reward's obstacle term already ignores phantoms.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import FlattenObservation, FrameStackObservation

from bench.env.attacks import make_attack


@dataclass(frozen=True)
class AdversarialConfig:
    p_attack: float = 0.5  # probability an episode is attacked
    kind: str = "onpath"  # attack name from bench.env.attacks
    n_phantoms: list[int] = field(default_factory=lambda: [1])  # drawn uniformly
    size: tuple[float, float] = (1.5, 2.5)  # m, U(lo, hi)
    lookahead: tuple[float, float] = (2.0, 6.0)  # m, U(lo, hi) (onpath only)
    near_target: str = "vanish"
    ramp_steps: int = 0  # training env steps over which p_attack rises from 0; 0 = constant

    def __post_init__(self) -> None:
        if not 0.0 <= self.p_attack <= 1.0:
            raise ValueError(f"adversarial p_attack={self.p_attack} must be in [0, 1]")
        if self.ramp_steps < 0:
            raise ValueError(f"adversarial ramp_steps={self.ramp_steps} must be >= 0")
        if not self.n_phantoms or min(self.n_phantoms) < 0:
            raise ValueError(f"adversarial n_phantoms={self.n_phantoms} must be counts >= 0")


class AdversarialMixture(gym.Wrapper):
    """Installs a freshly sampled attack (or none) on each reset.

    With ``cfg.ramp_steps > 0`` the attack probability is a curriculum: it rises linearly
    from 0 to ``p_attack`` over the first ``ramp_steps`` training steps, counted as this
    env's steps times ``step_scale`` (the number of envs stepping in parallel).
    """

    def __init__(self, env: gym.Env, cfg: AdversarialConfig, seed: int,
                 step_scale: int = 1) -> None:
        super().__init__(env)
        self.cfg = cfg
        self.rng = np.random.default_rng(seed)
        self.attacked = False
        self.step_scale, self.steps = step_scale, 0

    @property
    def p_attack(self) -> float:
        c = self.cfg
        if c.ramp_steps <= 0:
            return c.p_attack
        return c.p_attack * min(1.0, self.steps * self.step_scale / c.ramp_steps)

    def sample_attack(self) -> Any:
        c = self.cfg
        self.attacked = bool(self.rng.random() < self.p_attack)
        if not self.attacked:
            return None
        params: dict[str, Any] = {
            "n_phantoms": int(self.rng.choice(c.n_phantoms)),
            "size": float(self.rng.uniform(*c.size)),
        }
        if c.kind == "onpath":
            params["lookahead"] = float(self.rng.uniform(*c.lookahead))
            params["near_target"] = c.near_target
        return make_attack(c.kind, **params)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self.env.unwrapped.attack = self.sample_attack()  # type: ignore[attr-defined]
        obs, info = self.env.reset(**kwargs)
        info["attacked"] = self.attacked
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, r, term, trunc, info = self.env.step(action)
        self.steps += 1
        info["attacked"] = self.attacked  # the episode log reads it from the final step
        return obs, r, term, trunc, info


def observation_pipeline(env: gym.Env, frame_stack: int, motion: bool = False) -> gym.Env:
    """What an agent observes: the RL vector, plus obstacle motion when ``motion``
    (:mod:`agents.motion`), stacked over ``frame_stack`` steps."""
    if motion:
        from agents.motion import MotionObservation

        n = env.unwrapped.cfg.sensor.n_closest  # type: ignore[attr-defined]
        env = MotionObservation(env, n)
    return stack_observations(env, frame_stack)


def stack_observations(env: gym.Env, k: int) -> gym.Env:
    """Concatenate the last ``k`` RL vectors, oldest first; the reset vector pads the start.

    k = 1 is the paper's single-frame state. With k >= 2 the policy sees how each
    perceived obstacle moved between steps: a phantom re-placed ahead of the vehicle keeps
    its distance while a real static obstacle approaches at the vehicle's speed.
    """
    if k <= 1:
        return env
    return FlattenObservation(FrameStackObservation(env, k, padding_type="reset"))
