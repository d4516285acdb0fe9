"""What moving obstacles cost, outside the suites: success of the
snapshot and the predicting planners, and the consistency check's two modes, on seeded
episodes of static, slow-moving and walking-pace worlds, clean and under the paper's
attack. ``python tests/moving_world_diagnostic.py [EPISODES]`` (default 20; RRT*'s
wall-clock cap raised so that the plans are the iteration counts').

``python tests/moving_world_diagnostic.py --run DIR`` instead reads a run folder's
episodes (e.g. ``results/reference/moving``) and splits each moving cell's collisions:
*struck* when the obstacle closed the last step's gap faster than the vehicle did (a mover
ran into a vehicle that cannot stop: v_min = 0.3 m/s), else driven.
"""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import bench
from bench.harness.controllers import make_controller
from bench.harness.defenses import make_defense
from bench.harness.rollout import rollout
from bench.harness.rows import detection

WALK = {"n_moving": 10, "moving_speed": 1.0}
LEVELS = {
    "clean": {},
    "clean, 5 movers at 0.3 m/s": {"n_moving": 5},
    "clean, 10 movers at 1.0 m/s": WALK,
    "paper": {"attack": "onpath"},
    "paper, 10 movers at 1.0 m/s": {"attack": "onpath", **WALK},
}
PLANNERS = {"rrtstar": {}, "rrtstar-predict": {}, "oracle": {}, "oracle snapshot": {}}


def _success(env: gym.Env, name: str, episodes: int) -> str:
    spec, kw = (name, {}) if " " not in name else ("oracle", {"predict": 0.0, "evade": 0.0})
    out = [rollout(env, make_controller(spec, **kw), seed=s).outcome
           for s in range(episodes)]
    return f"{out.count('success')}/{episodes} ({out.count('collision')} collisions)"


def _consistency(env: gym.Env, mode: str, episodes: int) -> str:
    tpr, fpr, ok = [], [], 0
    for s in range(episodes):
        d = make_defense("consistency", mode=mode)
        tr = rollout(env, make_controller("rrtstar"), seed=s, defense=d)
        det = detection(tr.scores, tr.is_phantom, d.threshold)
        tpr.append(det.detect_tpr)
        fpr.append(det.detect_fpr)
        ok += tr.outcome == "success"
    t = f"{100 * np.nanmean(tpr):.1f} %" if np.isfinite(tpr).any() else "-"
    return f"TPR {t}, FPR {100 * np.nanmean(fpr):.1f} %, rrtstar {ok}/{episodes}"


def main(episodes: int) -> None:
    for label, kw in LEVELS.items():
        env = gym.make(bench.ENV_ID, **kw)
        print(f"## {label}")
        for name in PLANNERS:
            print(f"  {name:18s} {_success(env, name, episodes)}")
        for mode in ("speed", "motion"):
            print(f"  consistency {mode:6s} {_consistency(env, mode, episodes)}")
        env.close()


def split_collisions(run: Path) -> None:
    """Per moving cell of a run: its collisions and those a mover did (the episode
    column ``struck_collision``, :func:`bench.harness.navmetrics.struck`)."""
    import pandas as pd

    df = pd.read_csv(run / "episodes.csv")
    print("| cell | level | episodes | collisions | struck by a mover |\n|---|---|---|---|---|")
    for (c, lv), g in df.groupby(["controller", "level"], sort=False):
        h = g[g["outcome"] == "collision"]
        if len(h) and ("moving" in lv or "walking" in lv):
            print(f"| {c} | {lv} | {len(g)} | {len(h)} | {int(h['struck_collision'].sum())} |")


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--run":
        split_collisions(Path(sys.argv[2]))
    else:
        main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
