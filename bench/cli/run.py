"""``bench run``: run a suite, then its tables and figures (``bench report``)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import yaml

from bench.analysis.report import generate
from bench.errors import BenchError
from bench.harness.manifest import RunManifest
from bench.harness.runner import BACKENDS, default_out, run_suite
from bench.harness.store import MANIFEST
from bench.harness.suite import Suite, load_suite, parse_suite
from bench.validation import load_yaml


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--suite", default=None,
                   help="built-in suite name (aoi, aoi-budget, moving, resilience, "
                        "resilience-headline, smoke) or a path to a suite YAML "
                        "(default: the one in --out's manifest when resuming, else aoi)")
    p.add_argument("--out", type=Path, default=None,
                   help="run folder (default: results/<suite>-<timestamp>)")
    p.add_argument("--episodes", type=int, default=None, help="episodes per cell")
    p.add_argument("--controllers", default=None,
                   help="comma-separated controller names (from the suite, or any spec)")
    p.add_argument("--defenses", default=None,
                   help="comma-separated defenses crossed with every controller (none = no "
                        "defense), e.g. none,consistency (default: the suite's)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes, >= 1 (default: all cores)")
    p.add_argument("--backend", choices=list(BACKENDS), default="local")
    p.add_argument("--address", default=None,
                   help="Ray cluster address HOST:PORT (default: start a local Ray)")
    p.add_argument("--resume", action="store_true", help="finish an interrupted run in --out")
    p.add_argument("--force", action="store_true", help="overwrite an existing run in --out")
    p.add_argument("--quick", action="store_true", help="the suite's reduced grid (under a minute)")
    p.add_argument("--episode-timeout", type=float, default=None,
                   help="wall-time limit of one episode, seconds (default: the suite's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true", help="skip tables and figures")
    p.add_argument("--env", action="append", default=[], metavar="KEY=VALUE",
                   help="an env setting over the suite's, e.g. --env n_moving=10 (repeatable; "
                        "a level's own env settings still win)")


def env_overrides(items: list[str]) -> dict[str, Any]:
    """``KEY=VALUE`` pairs, each value read as YAML (``10``, ``1.5``, ``true``)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise BenchError(f"--env {item[:100]!r}: expected KEY=VALUE, e.g. n_moving=10")
        try:
            out[key.strip()] = load_yaml(text)
        except (yaml.YAMLError, ValueError) as e:
            raise BenchError(f"--env {item[:100]!r}: the value is not valid YAML") from e
    return out


def suite_from_args(args: argparse.Namespace) -> Suite:
    """The suite as the command line names and narrows it (or the one being resumed)."""
    if args.suite is None and args.resume and args.out is not None \
            and (args.out / MANIFEST).exists():
        recorded = RunManifest.load(args.out / MANIFEST)
        # Parsed again with its plugins loaded: a run needs them, a report does not.
        return parse_suite(json.loads(json.dumps(recorded.suite.to_dict())),
                           source=str(args.out / MANIFEST))
    suite = load_suite(args.suite or "aoi")
    ctrls = None if args.controllers is None else [
        c.strip() for c in args.controllers.split(",") if c.strip()]
    defs = None if args.defenses is None else [
        d.strip() for d in args.defenses.split(",") if d.strip()]
    suite = suite.with_overrides(episodes=args.episodes, controllers=ctrls, defenses=defs,
                                 quick=args.quick, env=env_overrides(args.env))
    if args.episode_timeout is not None:
        if not (math.isfinite(args.episode_timeout) and args.episode_timeout > 0):
            raise BenchError(f"--episode-timeout must be > 0, got {args.episode_timeout}")
        suite = replace(suite, episode_timeout_s=float(args.episode_timeout))
    return suite


def main(args: argparse.Namespace) -> int:
    if args.workers is not None and args.workers < 1:
        raise BenchError(f"--workers must be >= 1, got {args.workers}")
    suite = suite_from_args(args)
    out = args.out if args.out is not None else default_out(suite)
    res = run_suite(suite, out, workers=args.workers, backend=args.backend,
                    address=args.address, resume=args.resume, force=args.force,
                    progress=not args.no_progress, argv=["bench", *sys.argv[1:]])
    if not args.no_report:
        generate(res.out, df=res.df, manifest=res.manifest, quiet=args.no_progress)
    rate = res.episodes_run / res.wall_s if res.wall_s > 0 else float("nan")
    print(f"bench run: {res.episodes} episodes ({res.errors} errors); ran {res.episodes_run} "
          f"in {res.wall_s:.1f} s ({rate:.1f} ep/s) -> {res.out}/")
    return 0
