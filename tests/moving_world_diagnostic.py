"""What moving obstacles cost, before the moving levels enter the suites: success of the
snapshot and the predicting planners, and the consistency check's two modes, on seeded
episodes of static, slow-moving and walking-pace worlds, clean and under the paper's
attack. ``python tests/moving_world_diagnostic.py [EPISODES]`` (default 20; RRT*'s
wall-clock cap raised so that the plans are the iteration counts').

``python tests/moving_world_diagnostic.py --run DIR`` instead reads a run folder with its
trajectories (e.g. ``results/reference/moving`` after running the suite) and splits each
cell's collisions: *struck* when the obstacle closed the last step's gap faster than the
vehicle did (a mover ran into a vehicle that cannot stop: v_min = 0.3 m/s), else driven.
"""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import bench
from bench.analysis.figures import boxes_at
from bench.geometry import box_distance, clamp_to_boxes
from bench.harness.controllers import make_controller
from bench.harness.defenses import make_defense
from bench.harness.rollout import rollout
from bench.harness.rows import detection
from bench.harness.store import load_trajectories, task_lookup

WALK = {"n_moving": 10, "moving_speed": 1.0}
LEVELS = {
    "clean": {},
    "clean, 5 movers at 0.3 m/s": {"n_moving": 5},
    "clean, 10 movers at 1.0 m/s": WALK,
    "paper": {"attack": "onpath"},
    "paper, 10 movers at 1.0 m/s": {"attack": "onpath", **WALK},
}
PLANNERS = {"rrtstar": {}, "rrtstar-predict": {}, "oracle": {}, "oracle predict=3": {}}
CAP = {"time_budget": 10.0}


def _success(env: gym.Env, name: str, episodes: int) -> str:
    spec, kw = (name, {}) if " " not in name else ("oracle", {"predict": 3.0})
    out = [rollout(env, make_controller(spec, **CAP, **kw), seed=s).outcome
           for s in range(episodes)]
    return f"{out.count('success')}/{episodes} ({out.count('collision')} collisions)"


def _consistency(env: gym.Env, mode: str, episodes: int) -> str:
    tpr, fpr, ok = [], [], 0
    for s in range(episodes):
        d = make_defense("consistency", mode=mode)
        tr = rollout(env, make_controller("rrtstar", **CAP), seed=s, defense=d)
        det = detection(tr.scores, tr.is_phantom, d.threshold)
        tpr.append(det["detect_tpr"])
        fpr.append(det["detect_fpr"])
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


def struck(a: dict[str, np.ndarray], dt: float = 0.5, radius: float = 0.3) -> bool:
    """Whether an episode's collision was the obstacle's doing: over the last step, the
    box it hit closed the gap toward the vehicle faster than the vehicle closed it."""
    poses, t = a["poses"], len(a["poses"]) - 1
    now = boxes_at(a["obstacles"], a["obstacle_counts"], t)
    before = boxes_at(a["obstacles"], a["obstacle_counts"], t - 1)
    if t < 1 or len(now) != len(before):
        return False
    x, y = poses[t, :2]
    i = int(np.argmin(box_distance(x, y, now)))
    px, py = poses[t - 1, :2]
    cx, cy = clamp_to_boxes(px, py, before[i:i + 1])
    gap = np.array([cx[0] - px, cy[0] - py])
    n = gap / max(float(np.hypot(*gap)), 1e-9)  # from the vehicle toward the box
    box_v = ((now[i, :2] + now[i, 2:]) - (before[i, :2] + before[i, 2:])) / 2 / dt
    car_v = (poses[t, :2] - poses[t - 1, :2]) / dt
    return bool(-box_v @ n > car_v @ n)


def split_collisions(run: Path) -> None:
    import pandas as pd

    df = pd.read_csv(run / "episodes.csv")
    lookup = task_lookup(run)
    hit = df[df["outcome"] == "collision"]
    print("| cell | level | episodes | collisions | struck by a mover |\n|---|---|---|---|---|")
    for (c, lv), g in df.groupby(["controller", "level"], sort=False):
        h = hit[(hit["controller"] == c) & (hit["level"] == lv)]
        if not len(h) or ("moving" not in lv and "walking" not in lv):
            continue
        n = 0
        for e in h["episode"]:
            tid = lookup[(c, lv, int(e))]
            n += struck(load_trajectories(run, tid)[int(e)])
        print(f"| {c} | {lv} | {len(g)} | {len(h)} | {n} |")


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--run":
        split_collisions(Path(sys.argv[2]))
    else:
        main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
