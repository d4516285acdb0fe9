"""``bench report DIR``: tables and figures of a run folder, again, from its CSV."""

from __future__ import annotations

import argparse
from pathlib import Path

from bench.analysis.report import generate
from bench.errors import BenchError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", type=Path, help="a 'bench run' output folder")
    p.add_argument("--reference", type=Path, default=None,
                   help="the paper's numbers (default: paper/reference.yaml of this checkout)")
    p.add_argument("--fig-episodes", default=None,
                   help="comma-separated episode indices for trajectory panels (default: 0)")


def main(args: argparse.Namespace) -> int:
    if not args.dir.is_dir():
        raise BenchError(f"{args.dir} is not a folder")
    eps = None
    if args.fig_episodes:
        try:
            eps = [int(x) for x in args.fig_episodes.split(",") if x.strip()]
        except ValueError as e:
            raise BenchError(f"--fig-episodes: expected integers, got {args.fig_episodes!r}") from e
    res = generate(args.dir, reference=args.reference, fig_episodes=eps)
    print(f"bench report: wrote {', '.join(res['written'])} in {args.dir}/")
    return 0
