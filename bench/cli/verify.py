"""``bench verify``: rerun a committed reference (or a slice) and compare it row by row."""

from __future__ import annotations

import argparse
from pathlib import Path

from bench.workflows.verify import reference_dir, render, verify


def _names(text: str | None) -> list[str] | None:
    return None if text is None else [n.strip() for n in text.split(",") if n.strip()]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--suite", default=None,
                   help="a committed reference by suite name (results/reference/NAME)")
    p.add_argument("--ref", type=Path, default=None, help="or any run folder to rerun")
    p.add_argument("--controllers", default=None, help="comma list of the reference's controllers")
    p.add_argument("--levels", default=None, help="comma list of the reference's levels")
    p.add_argument("--episodes", type=int, default=None,
                   help="the first N episodes of each cell (default: all)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all)")
    p.add_argument("--out", type=Path, default=None,
                   help="keep the rerun in this folder (default: a temporary one)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def main(args: argparse.Namespace) -> int:
    ref = reference_dir(args.suite, args.ref)
    v = verify(ref, controllers=_names(args.controllers), levels=_names(args.levels),
               episodes=args.episodes, workers=args.workers, out=args.out,
               progress=not args.no_progress)
    print(render(v))
    return 0 if v.equal else 1
