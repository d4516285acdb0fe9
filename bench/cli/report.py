"""``bench report DIR``: tables and figures of a run folder, again, from its CSV."""

from __future__ import annotations

import argparse
from pathlib import Path

from bench.analysis.compare import merge_runs
from bench.analysis.report import generate
from bench.errors import BenchError
from bench.harness.store import EPISODES_CSV, MANIFEST, refuse_links, write_csv, write_json


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", type=Path, help="a 'bench run' output folder")
    p.add_argument("--reference", type=Path, default=None,
                   help="the paper's numbers (default: paper/reference.yaml of this checkout)")
    p.add_argument("--fig-episodes", default=None,
                   help="comma-separated episode indices for trajectory panels (default: 0)")
    p.add_argument("--failures", type=int, default=0, metavar="K",
                   help="also draw each cell's first K episodes that did not succeed, in "
                   "figures/failures/ (needs the run's trajectories/; default 0: none)")
    p.add_argument("--with", dest="refs", type=Path, action="append", default=[],
                   metavar="REF", help="a reference run of the same cells (e.g. "
                   "results/reference/aoi) whose other controllers join the tables; repeatable")
    p.add_argument("--out", type=Path, default=None,
                   help="where the merged report goes with --with (default: DIR/compare)")


def main(args: argparse.Namespace) -> int:
    if not args.dir.is_dir():
        raise BenchError(f"{args.dir} is not a folder")
    eps = None
    if args.fig_episodes:
        try:
            eps = [int(x) for x in args.fig_episodes.split(",") if x.strip()]
        except ValueError as e:
            raise BenchError(f"--fig-episodes: expected integers, got {args.fig_episodes!r}") from e
    if not args.refs:
        if args.failures < 0:
            raise BenchError(f"--failures must be >= 0, got {args.failures}")
        res = generate(args.dir, reference=args.reference, fig_episodes=eps,
                       failures=args.failures)
        print(f"bench report: wrote {', '.join(res['written'])} in {args.dir}/")
        return 0
    for ref in args.refs:
        if not ref.is_dir():
            raise BenchError(f"--with {ref}: not a folder")
    df, manifest = merge_runs(args.dir, args.refs)
    out = args.out or args.dir / "compare"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BenchError(f"cannot create {out}: {e.strerror or e}") from e
    refuse_links(out)
    write_csv(out / EPISODES_CSV, df)
    write_json(out / MANIFEST, manifest.to_json())
    res = generate(out, df=df, manifest=manifest, reference=args.reference)
    print(f"bench report: {args.dir} with {', '.join(map(str, args.refs))}: wrote "
          f"{', '.join([EPISODES_CSV, MANIFEST, *res['written']])} in {out}/")
    return 0
