"""Compare the plugin with the built-ins on the same seeded episodes, clean and attacked.

    python examples/plugin-dwa/compare.py --episodes 20

Every controller sees the same layouts (paired design); the table gives success counts,
mean steps of successful episodes and mean decision time per step.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import bench
from bench.harness.controllers import make_controller
from bench.harness.rollout import rollout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--controllers", default="dwa,apf,rrtstar,oracle,blind")
    args = ap.parse_args()
    print(f"{'controller':<10} {'attack':<7} {'success':>8} {'steps':>6} {'ms/step':>8}")
    for attack in (None, "onpath"):
        env = gym.make(bench.ENV_ID, attack=attack)
        for name in args.controllers.split(","):
            ctrl = make_controller(name)
            trs = [rollout(env, ctrl, seed=s) for s in range(args.episodes)]
            ok = [t for t in trs if t.outcome == "success"]
            steps = np.mean([t.steps for t in ok]) if ok else float("nan")
            ms = np.mean(np.concatenate([t.decision_ms for t in trs]))
            print(f"{name:<10} {attack or 'none':<7} {len(ok):>4}/{len(trs):<3} "
                  f"{steps:>6.0f} {ms:>8.2f}")


if __name__ == "__main__":
    main()
