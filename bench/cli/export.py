"""``bench export RUN --ompl-db FILE``: a run folder as OMPL's benchmark database."""

from __future__ import annotations

import argparse
from pathlib import Path

from bench.analysis.arena import export_ompl_db
from bench.errors import BenchError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", type=Path, help="a finished 'bench run' output folder")
    p.add_argument("--ompl-db", type=Path, required=True, metavar="FILE",
                   help="the SQLite file to write (OMPL's benchmark schema; Planner Arena "
                        "opens it); replaced if it exists")


def main(args: argparse.Namespace) -> int:
    if not args.dir.is_dir():
        raise BenchError(f"{args.dir} is not a folder")
    if args.ompl_db.is_dir():
        raise BenchError(f"--ompl-db {args.ompl_db} is a folder; give a file name")
    n = export_ompl_db(args.dir, args.ompl_db)
    print(f"bench export: wrote {args.ompl_db} ({n['experiments']} experiments, "
          f"{n['planners']} planners, {n['runs']} runs)")
    return 0
