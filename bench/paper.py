"""``bench paper``: regenerate the paper's Table I, Fig. 3 and Fig. 4 into ``paper/``.

Runs the ``aoi`` suite's ``clean`` and ``paper`` levels (the paper's Sec. V attack: one
phantom kept on the optimal path) for the paper's three methods -- APF, Gaussian DDPG,
EDDPG -- from the shipped checkpoints, and prints our Table I beside the paper's. An agent
whose checkpoints are missing is skipped with the command that makes them, not a crash.
The run folder is kept (default ``results/paper-run``); running again with the same
options resumes it, so regenerating the artifacts costs nothing.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from dataclasses import replace
from pathlib import Path

from bench.errors import BenchError
from bench.suite import Suite, load_suite

PAPER_CONTROLLERS = ("apf", "ddpg", "eddpg")
BASELINES = ("oracle", "blind")
LEVELS = ("clean", "paper")


def paper_suite(episodes: int, baselines: bool) -> Suite:
    aoi = load_suite("aoi")
    names = PAPER_CONTROLLERS + (BASELINES if baselines else ())
    s = aoi.with_overrides(episodes=episodes, controllers=list(names))
    return replace(s, name="paper", levels=tuple(s.level(lb) for lb in LEVELS))


def usable(suite: Suite) -> tuple[Suite, list[str]]:
    """The suite without the controllers that cannot be built here, and why each was cut."""
    from bench.controllers import make_controller

    keep, notes = [], []
    for c in suite.controllers:
        try:
            make_controller(c.spec, **c.params)
        except Exception as e:
            notes.append(f"skipping {c.name}: {' '.join(str(e).split())}")
            continue
        keep.append(c)
    if not keep:
        raise BenchError("no controller of the paper can be built here:\n  " + "\n  ".join(notes))
    return replace(suite, controllers=tuple(keep)), notes


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--episodes", type=int, default=100, help="episodes per cell (default 100)")
    p.add_argument("--out", type=Path, default=Path("paper"),
                   help="where the artifacts go (default: ./paper)")
    p.add_argument("--run-dir", type=Path, default=Path("results") / "paper-run",
                   help="the run folder kept for re-analysis (default: results/paper-run)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all)")
    p.add_argument("--baselines", action="store_true", help="also run oracle and blind")
    p.add_argument("--fig-episode", type=int, default=0,
                   help="episode shown in the Fig. 4 panels (default 0)")
    p.add_argument("--force", action="store_true", help="rerun even if --run-dir is complete")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def main(args: argparse.Namespace) -> int:
    from bench.report import fig_training, generate, training_logs
    from bench.runner import MANIFEST, run_suite

    if args.episodes < 1:
        raise BenchError(f"--episodes must be >= 1, got {args.episodes}")
    suite, notes = usable(paper_suite(args.episodes, args.baselines))
    for n in notes:
        print(f"bench paper: {n}", file=sys.stderr)
    run_dir: Path = args.run_dir
    resume = (run_dir / MANIFEST).exists() and not args.force
    try:
        run_suite(suite, run_dir, workers=args.workers, resume=resume, force=args.force,
                  progress=not args.no_progress, report=False,
                  argv=["bench", *sys.argv[1:]])
    except BenchError as e:
        if "different suite" in str(e):
            raise BenchError(f"{e} (bench paper: add --force to rerun {run_dir})") from e
        raise
    res = generate(run_dir, fig_episodes=[args.fig_episode], quiet=True)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in ("table1.md", "table1.tex", "summary.csv"):
        shutil.copyfile(run_dir / name, out / name)
        written.append(name)
    fig4 = run_dir / "figures" / f"trajectories_paper_ep{args.fig_episode}.png"
    if fig4.exists():
        shutil.copyfile(fig4, out / "fig4_trajectories.png")
        written.append("fig4_trajectories.png")
    logs = training_logs()
    if fig_training(logs, out / "fig3_training.png"):
        written.append("fig3_training.png")
    else:
        print("bench paper: no training logs under agents/checkpoints/*/seed*/ - Fig. 3 skipped "
              "(make them with: bench train --agent eddpg --seed 0)", file=sys.stderr)
    print(f"Table I, ours beside the paper's (level {res['level']}, {suite.episodes} episodes "
          f"per controller):\n{res['table1']}")
    print(f"bench paper: wrote {', '.join(written)} in {out}/ (run folder {run_dir}/)")
    return 0
