"""``bench perf``: speed of the env, the controllers and (``--train``) the training loop."""

from __future__ import annotations

import argparse
import json
import os
import platform
from typing import Any

from bench.analysis.perf import controller_latency, defense_cost, env_report, planner_cost
from bench.errors import BenchError
from bench.plugins import load_object

# The training benchmark is the agents' own; named here, imported only for --train.
TRAIN_REPORT = "agents.perf:train_report"
PICK_LEVERS = "agents.perf:pick_levers"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--seconds", type=float, default=2.0, help="time per env measurement")
    parser.add_argument("--controllers", default="apf,rrtstar,oracle,blind,ddpg,eddpg,eddpg-motion",
                        help="controllers to time (comma list; empty for none)")
    parser.add_argument("--episodes", type=int, default=5, help="episodes per controller")
    parser.add_argument("--no-defenses", action="store_true",
                        help="skip the defenses' decision time (defense_ms_per_step)")
    parser.add_argument("--train", action="store_true", help="also measure the training loop")
    parser.add_argument("--train-steps", type=int, default=20000)
    parser.add_argument("--train-repeats", type=int, default=1, metavar="R",
                        help="with --train: time the levers R rounds in turn; each "
                             "lever's median rate (default 1)")
    parser.add_argument("--levers", default=None, metavar="A,B",
                        help="with --train: time only these levers (comma list; the "
                             "baseline sb3_update always; default all)")


def main(args: argparse.Namespace) -> int:
    if (args.seconds <= 0 or args.episodes <= 0 or args.train_steps <= 0
            or args.train_repeats <= 0):
        raise BenchError("--seconds, --episodes, --train-steps and --train-repeats must "
                         "be > 0")
    if (args.levers is not None or args.train_repeats != 1) and not args.train:
        raise BenchError("--levers and --train-repeats go with --train")
    levers = [n for n in args.levers.split(",") if n] if args.levers is not None else None
    if args.train:  # a bad lever name fails now, not after the env measurements
        load_object(PICK_LEVERS, "training levers")(levers)
    report: dict[str, Any] = {"host": platform.node(), "cpu_count": os.cpu_count(),
                              "python": platform.python_version()}
    report.update(env_report(args.seconds))
    names = [n for n in args.controllers.split(",") if n]
    if names:
        report["controller_ms_per_step"] = controller_latency(names, args.episodes, seed=0)
    if "rrtstar" in names:
        report["rrtstar_decision_cost"] = planner_cost("rrtstar", args.episodes, seed=0)
    if not args.no_defenses:
        report["defense_ms_per_step"] = defense_cost(args.episodes, seed=0)
    if args.train:
        report["train"] = load_object(TRAIN_REPORT, "training benchmark")(
            args.train_steps, levers, args.train_repeats)
    print(json.dumps(report) if args.json else json.dumps(report, indent=2))
    return 0
