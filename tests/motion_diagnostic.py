"""How separable the motion features are: per attack, the share of phantom and of real
box-steps whose displacement feature is non-zero, with the ``blind`` pure-pursuit
controller driving (no learned policy involved). ``python tests/motion_diagnostic.py``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import bench
from agents.motion import GATE
from agents.wrappers import observation_pipeline
from bench.harness.controllers import make_controller

CASES = {
    "paper": {"attack": "onpath", "attack_params": {"n_phantoms": 1}},
    "creep": {"attack": "creep", "attack_params": {"n_phantoms": 1}},
    "leapfrog": {"attack": "leapfrog", "attack_params": {"n_phantoms": 1}},
    "static-1": {"attack": "static", "attack_params": {"n_phantoms": 1}},
    "paper-moving": {"attack": "onpath", "attack_params": {"n_phantoms": 1}, "n_moving": 5},
}


def steps_moved(kwargs: dict, episodes: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """Displacement (m) of every phantom and every real box-step among the 5 closest."""
    env = observation_pipeline(gym.make(bench.ENV_ID, **kwargs), 1, motion=True)
    raw = env.unwrapped
    ph, real = [], []
    for ep in range(episodes):
        obs, _ = env.reset(seed=1000 + ep)
        ctrl = make_controller("blind")
        ctrl.reset(raw.perceive(), seed=ep)
        for _ in range(500):
            obs, _, term, trunc, _ = env.step(np.asarray(ctrl.act(raw.perceive()), np.float32))
            m = obs[17:].reshape(5, 2)
            for k, i in enumerate(raw.observe()[1][:5]):
                (ph if i < 0 else real).append(float(np.hypot(*m[k])) * GATE)
            if term or trunc:
                break
    return np.array(ph), np.array(real)


def main() -> None:
    print("| attack | phantom box-steps | moving (> 1 cm) | median step | real box-steps | "
          "moving |\n|---|---|---|---|---|---|")
    for label, kw in CASES.items():
        ph, real = steps_moved(kw)
        print(f"| {label} | {len(ph)} | {np.mean(ph > 0.01):.0%} | {np.median(ph):.3f} m | "
              f"{len(real)} | {np.mean(real > 0.01):.1%} |")


if __name__ == "__main__":
    main()
