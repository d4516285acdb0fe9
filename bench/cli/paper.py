"""``bench paper``: the paper's Table I, Fig. 3 and Fig. 4 into ``paper/``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bench.analysis.paper import make_paper


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--episodes", type=int, default=100, help="episodes per cell (default 100)")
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
    p.add_argument("--allow-dirty", action="store_true",
                   help="run with uncommitted code changes; the artifacts say so in bold")


def main(args: argparse.Namespace) -> int:
    res = make_paper(episodes=args.episodes, baselines=args.baselines, out=args.out,
                     run_dir=args.run_dir, workers=args.workers, fig_episode=args.fig_episode,
                     force=args.force, progress=not args.no_progress,
                     argv=["bench", *sys.argv[1:]], allow_dirty=args.allow_dirty)
    print(f"Table I, ours beside the paper's (level {res['level']}, {res['episodes']} episodes "
          f"per controller):\n{res['table1']}")
    print(f"bench paper: wrote {', '.join(res['written'])} in {args.out}/ "
          f"(run folder {res['run_dir']}/)")
    return 0
