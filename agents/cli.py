"""``bench train``: the agents' command, named (not imported) by :mod:`bench.cli`."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.checkpoint import ACTOR_FILE
from agents.config import AGENTS
from agents.resume import has_state
from agents.train import train
from bench.errors import BenchError

DEFAULT_OUT = Path("runs")  # never the shipped checkpoints unless asked for with --out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--agent", choices=AGENTS, help="the recipe agents/<agent>.yaml")
    parser.add_argument("--study", default=None, metavar="NAME",
                        help="train every variant of a study of agents/studies.yaml (with "
                             "--seeds; into <out>/<study>/<variant>/seed<S>, default out "
                             "runs/studies); report it with bench paper --study NAME")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--variants", default=None, metavar="A,B",
                        help="with --study: train only these variants (default all)")
    parser.add_argument("--seeds", default=None, metavar="0-4",
                        help="train several seeds (a range a-b or a comma list) in parallel, "
                             "each in <out>/seed<S> (default out: runs/<agent>); finished "
                             "seeds are skipped")
    parser.add_argument("--workers", type=int, default=1,
                        help="with --seeds: seeds trained at once (one process each)")
    parser.add_argument("--backend", choices=["local", "ray"], default="local",
                        help="with --seeds: a local process pool, or Ray")
    parser.add_argument("--address", default=None,
                        help="with --backend ray: a cluster HOST:PORT (default: a local Ray)")
    parser.add_argument("--steps", type=int, default=None, help="env steps (default: YAML)")
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default: runs/<agent>/seed<S>; the shipped "
                             "checkpoints are agents/checkpoints/<agent>/seed<S>)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override a hyperparameter of <agent>.yaml")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("--force", action="store_true",
                        help="overwrite a checkpoint already in --out, and start a stopped "
                             "run over instead of resuming it")
    parser.add_argument("--batched", action="store_true",
                        help="with --seeds: train the seeds in one process, their networks "
                             "stacked as batched matrix products (one update for all; "
                             "started over, never resumed)")
    parser.add_argument("--no-progress", action="store_true")


def main(args: argparse.Namespace) -> int:
    if (args.agent is None) == (args.study is None):
        raise BenchError("bench train needs --agent A or --study NAME (one of them)")
    if args.batched and (args.seeds is None or args.study is not None):
        raise BenchError("--batched goes with --seeds (and --agent)")
    if args.study is not None:
        return _study(args)
    if args.seeds is not None:
        return _batched(args) if args.batched else _many(args)
    if args.backend != "local" or args.workers != 1:
        raise BenchError("--workers and --backend go with --seeds")
    out = args.out or DEFAULT_OUT / args.agent / f"seed{args.seed}"
    if (out / ACTOR_FILE).exists() and not args.force and not has_state(out):
        raise BenchError(f"{out} already holds a checkpoint; use --force to overwrite it or "
                         "--out to train elsewhere")
    if args.threads < 1:
        raise BenchError(f"--threads must be >= 1, got {args.threads}")
    card = train(args.agent, args.seed, out, args.steps, args.overrides,
                 progress=not args.no_progress, threads=args.threads, fresh=args.force)
    v = card["validation"]
    print(json.dumps({"out": str(out), "steps": card["steps"], "wall_time_s": card["wall_time_s"],
                      "cpu_time_s": card["cpu_time_s"],
                      "time_to_target_s": card["time_to_target_s"],
                      "cpu_time_to_target_s": card["cpu_time_to_target_s"],
                      "best_step": v.get("step"),
                      "val_success_clean": v.get("clean", {}).get("success"),
                      "val_success_attack": v.get("attack", {}).get("success")}))
    return 0


def _many(args: argparse.Namespace) -> int:
    from agents.config import load_config
    from agents.multiseed import parse_seeds, train_seeds

    if args.threads < 1:
        raise BenchError(f"--threads must be >= 1, got {args.threads}")
    seeds = parse_seeds(args.seeds)
    root = args.out or DEFAULT_OUT / args.agent
    total = args.steps or load_config(args.agent, args.overrides).total_timesteps
    results = train_seeds(args.agent, seeds, root, workers=args.workers, backend=args.backend,
                          address=args.address, steps=args.steps, overrides=args.overrides,
                          threads=args.threads, force=args.force, total=total)
    print(json.dumps({"out": str(root), "trained": [r.seed for r in results],
                      "seeds": seeds}))
    return 0


def _batched(args: argparse.Namespace) -> int:
    from agents.batched import train_batched
    from agents.multiseed import parse_seeds, to_train

    if args.backend != "local" or args.workers != 1 or args.threads != 1:
        raise BenchError("--batched trains its seeds in one process on one thread: leave "
                         "--workers, --backend and --threads at their defaults")
    seeds = parse_seeds(args.seeds)
    root = args.out or DEFAULT_OUT / args.agent
    todo = [s for s in seeds if to_train(f"seed {s}", root / f"seed{s}", args.force)]
    cards = train_batched(args.agent, todo, root, args.steps, args.overrides,
                          progress=not args.no_progress) if todo else []
    print(json.dumps({"out": str(root), "trained": [c["seed"] for c in cards],
                      "seeds": seeds, "batched": True}))
    return 0


def _count(n: int, word: str) -> str:
    return f"{n} {word}{'s' * (n != 1)}"


def _study(args: argparse.Namespace) -> int:
    from agents.multiseed import parse_seeds, train_jobs
    from agents.studies import (
        DEFAULT_ROOT,
        load_study,
        study_jobs,
        write_manifest,
    )

    if args.seeds is None:
        raise BenchError("--study needs --seeds (e.g. --seeds 0-2)")
    if args.overrides:
        raise BenchError("--set does not go with --study: a study's variants carry their own")
    if args.threads < 1:
        raise BenchError(f"--threads must be >= 1, got {args.threads}")
    if args.steps is not None and args.steps <= 0:
        raise BenchError(f"--steps must be > 0, got {args.steps}")
    seeds = parse_seeds(args.seeds)
    root = args.out or DEFAULT_ROOT
    picked = args.variants.split(",") if args.variants else None
    jobs = study_jobs(args.study, seeds, root, args.steps, args.threads, variants=picked)
    manifest = write_manifest(args.study, seeds, root, args.steps)
    n = len(jobs) // len(seeds)
    print(f"bench train --study {args.study}: {_count(len(jobs), 'run')} ({_count(n, 'variant')} "
          f"x {_count(len(seeds), 'seed')}) into {manifest.parent}", flush=True)
    elsewhere = [f"{v} ({src})" for v, spec in load_study(args.study).variants.items()
                 if (src := spec.trained_elsewhere())]
    if elsewhere:
        print(f"  not trained here: {', '.join(elsewhere)}", flush=True)
    results = train_jobs(jobs, workers=args.workers, backend=args.backend,
                         address=args.address, force=args.force)
    print(json.dumps({"out": str(manifest.parent), "trained": [str(r.out) for r in results]}))
    return 0
