"""``bench list``: the controllers, attacks and suites this installation knows."""

from __future__ import annotations

import argparse

from bench.env.attacks import ATTACKS
from bench.harness.controllers import available
from bench.harness.suite import builtin_names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("what", nargs="?", choices=["controllers", "attacks", "suites"],
                        help="list only this kind")


def main(args: argparse.Namespace) -> int:
    sections = {
        "controllers": [f"{n:12s} {src}" for n, src in sorted(available().items())],
        "attacks": [f"{n:12s} {cls.__doc__.splitlines()[0] if cls.__doc__ else ''}"
                    for n, cls in sorted(ATTACKS.items())],
        "suites": builtin_names(),
    }
    for name, rows in sections.items():
        if args.what and args.what != name:
            continue
        print(f"{name}:")
        for r in rows:
            print(f"  {r}")
    return 0
