"""``bench paper``: the paper's Table I, Fig. 3 and Fig. 4 into ``paper/``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bench.workflows.paper import make_paper


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--episodes", type=int, default=None,
                   help="episodes per cell (default 100; with --study 300)")
    p.add_argument("--out", type=Path, default=Path("paper"),
                   help="where the artifacts go (default: ./paper)")
    p.add_argument("--run-dir", type=Path, default=None,
                   help="the run folder kept for re-analysis (default: results/paper-<hash>, "
                        "one per set of options)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all)")
    p.add_argument("--baselines", action="store_true", help="also run oracle and blind")
    p.add_argument("--fig-episode", type=int, default=0,
                   help="episode shown in the Fig. 4 panels (default 0)")
    p.add_argument("--force", action="store_true", help="rerun even if --run-dir is complete")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--study", default=None, metavar="NAME",
                   help="report a training study instead (ablation, transfer, motion, recipe: "
                        "agents/studies.yaml; trained with bench train --study NAME): NAME.csv, "
                        "NAME.md, NAME.png in --out; "
                        "--episodes is then per variant and level (default 300)")
    p.add_argument("--runs", type=Path, default=Path("runs") / "studies",
                   help="with --study: where bench train --study put it (default runs/studies)")
    p.add_argument("--allow-dirty", action="store_true",
                   help="run with uncommitted code changes; the artifacts say so in bold")


def main(args: argparse.Namespace) -> int:
    if args.study is not None:
        return _study(args)
    res = make_paper(episodes=args.episodes or 100, baselines=args.baselines, out=args.out,
                     run_dir=args.run_dir, workers=args.workers, fig_episode=args.fig_episode,
                     force=args.force, progress=not args.no_progress,
                     argv=["bench", *sys.argv[1:]], allow_dirty=args.allow_dirty)
    print(f"Table I, ours beside the paper's (level {res['level']}, {res['episodes']} episodes "
          f"per controller):\n{res['table1']}")
    print(f"bench paper: wrote {', '.join(res['written'])} in {args.out}/ "
          f"(run folder {res['run_dir']}/)")
    return 0


def _study(args: argparse.Namespace) -> int:
    from bench.workflows.studies import make_study

    res = make_study(args.study, runs=args.runs, episodes=args.episodes or 300, out=args.out,
                     run_dir=args.run_dir, workers=args.workers, force=args.force,
                     progress=not args.no_progress, argv=["bench", *sys.argv[1:]],
                     allow_dirty=args.allow_dirty)
    print(f"bench paper --study {args.study}: wrote {', '.join(res['written'])} in "
          f"{args.out}/ ({res['rows']} rows; run folder {res['run_dir']}/)")
    return 0
