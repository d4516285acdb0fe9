"""The ``bench`` command line: a thin shell over importable functions (the CLI layer).

Each subcommand lives in its own module exposing ``add_arguments(parser)`` and
``main(args) -> int``; only the chosen one is imported. A :class:`BenchError` (bad input)
prints one line on stderr and exits with status 2; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from bench.errors import BenchError

# command -> (module, help). Modules are named, not imported, until their command runs:
# ``train`` is the agents' own command (``agents.cli``), so bench never imports agents.
COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("bench.cli.run", "run a suite (controllers x attack levels x episodes)"),
    "report": ("bench.cli.report", "regenerate tables and figures of a run folder"),
    "replay": ("bench.cli.replay", "animate one episode of a run folder (GIF or MP4)"),
    "export": ("bench.cli.export", "write a run folder as OMPL's benchmark database"),
    "paper": ("bench.cli.paper", "regenerate the paper's Table I, Fig. 3 and Fig. 4"),
    "train": ("agents.cli", "train a DDPG or EDDPG agent"),
    "list": ("bench.cli.list", "list controllers, attacks and suites"),
    "perf": ("bench.cli.perf", "measure env, controller and training speed"),
    "verify": ("bench.cli.verify", "rerun a committed reference and compare it row by row"),
}


class _Version(argparse.Action):
    """``bench --version``: the package's version and the commit of this checkout."""

    def __init__(self, option_strings: list[str], dest: str, **kwargs: object) -> None:
        super().__init__(option_strings, dest, nargs=0, help="show the version and exit")

    def __call__(self, parser: argparse.ArgumentParser, *args: object) -> None:
        from importlib.metadata import version

        from bench.harness.provenance import dirty_code, git_commit

        commit = git_commit()
        where = "not a git checkout" if commit is None else \
            f"commit {commit[:12]}{' + uncommitted code' if dirty_code() else ''}"
        print(f"aoi-bench {version('aoi-bench')} ({where})")
        parser.exit()


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bench", description="aoi-bench: AGV navigation under Adversarial Obstacle Injection"
    )
    parser.add_argument("--version", action=_Version)
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        # SUPPRESS: an absent sub-level flag must not reset a top-level `bench --debug`
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help="show tracebacks on errors")
        if name == command:
            importlib.import_module(module).add_arguments(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    # Not list(...): importing bench.cli.list binds the name "list" in this package.
    argv = [*(sys.argv[1:] if argv is None else argv)]
    command = next((a for a in argv if not a.startswith("-")), None)
    if command is not None and command not in COMMANDS:
        print(f"bench: error: unknown command {command!r}; valid: {', '.join(COMMANDS)}",
              file=sys.stderr)
        return 2
    try:
        parser = build_parser(command)
    except ImportError as e:
        print(f"bench: error: command {command!r} is not available: {e}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    module = importlib.import_module(COMMANDS[args.command][0])
    try:
        return int(module.main(args) or 0)
    except BenchError as e:
        if args.debug:
            raise
        print(f"bench {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"bench {args.command}: interrupted", file=sys.stderr)
        return 130

