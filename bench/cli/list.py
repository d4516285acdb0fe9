"""``bench list``: the controllers, attacks, defenses and suites this installation knows."""

from __future__ import annotations

import argparse

from bench.env.attacks import available_attacks, resolve_attack
from bench.harness.controllers import available
from bench.harness.defenses import available_defenses, resolve_defense
from bench.harness.suite import builtin_names
from bench.plugins import keyword_parameters


def _line(name: str, cls: type, note: str = "") -> str:
    """``name  first doc line`` and the class's parameters with their defaults."""
    doc = (cls.__doc__ or "").strip().splitlines()
    params = ", ".join(f"{k}={v!r}" for k, v in keyword_parameters(cls).items())
    return f"{name:12s} {doc[0] if doc else ''}{note}\n{'':14s} params: {params}"


def _attack_line(name: str) -> str:
    cls = resolve_attack(name)
    channel = "set by its parameter" if "channel" in keyword_parameters(cls) else cls.channel
    return _line(name, cls, f" (channel: {channel})")


def _defense_line(name: str) -> str:
    cls = resolve_defense(name)
    return _line(name, cls, " (needs scan_rays > 0)" if cls.needs_scan else "")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("what", nargs="?", choices=["controllers", "attacks", "defenses", "suites"],
                        help="list only this kind")


def main(args: argparse.Namespace) -> int:
    sections = {
        "controllers": [f"{n:12s} {src}" for n, src in sorted(available().items())],
        "attacks": [_attack_line(n) for n in sorted(available_attacks())],
        "defenses": ["none         no defense: the controller sees every perceived box"]
        + [_defense_line(n) for n in sorted(available_defenses())],
        "suites": builtin_names(),
    }
    for name, rows in sections.items():
        if args.what and args.what != name:
            continue
        print(f"{name}:")
        for r in rows:
            print(f"  {r}")
    return 0
