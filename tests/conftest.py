"""Helpers shared by the test modules: the CLI as a user runs it, suite files, the
one-line-error check, and the small env and training settings that keep tests short."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

# make test runs two test processes on two cores (pytest -n 2): one thread each for the
# numerical libraries, here and in every process a test starts, or they oversubscribe.
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
BENCH = [sys.executable, "-m", "bench.cli"]
SMALL_ENV = "{n_obstacles: 12, start_target_min: 15.0, start_target_max: 20.0, max_steps: 120}"
# Training overrides for runs of a few hundred steps (smoke tests of the training loop).
TINY = ["learning_starts=200", "eval.freq=400", "eval.episodes=2", "buffer_size=2000",
        "n_envs=2", "batch_size=32"]


def cli_env(extra_path: Path | None = None) -> dict[str, str]:
    """The environment of a ``bench`` subprocess: this folder on the path (test plugins)."""
    env = dict(os.environ)
    paths = [str(TESTS)] + ([str(extra_path)] if extra_path else [])
    env["PYTHONPATH"] = os.pathsep.join([*paths, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def run(*args: str, extra_path: Path | None = None, cwd: Path | None = None
        ) -> subprocess.CompletedProcess:
    """``bench ARGS`` in a subprocess, as a user types it."""
    return subprocess.run([*BENCH, *args], capture_output=True, text=True,
                          env=cli_env(extra_path), timeout=240, cwd=cwd)


def bench(*args: str, check: bool = True, **kw) -> subprocess.CompletedProcess:
    """``bench ARGS`` that must succeed (unless ``check`` is false)."""
    r = subprocess.run([*BENCH, *args], capture_output=True, text=True, env=cli_env(),
                       timeout=240, **kw)
    return _succeeded(r, args) if check else r


def _succeeded(r: subprocess.CompletedProcess, args: tuple[str, ...]
               ) -> subprocess.CompletedProcess:
    if r.returncode != 0:
        raise AssertionError(f"bench {' '.join(args)} -> {r.returncode}\n{r.stderr[-3000:]}")
    return r


def suite_file(tmp_path: Path, body: str, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(body))
    return p


def one_line_error(r: subprocess.CompletedProcess, pattern: str) -> None:
    """The command failed with status 2 and one line matching ``pattern``, no traceback."""
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert re.search(pattern, lines[0]), lines[0]


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``bench ARGS`` in this process (``bench.cli.main``), for the many tests of what a
    command refuses: the same exit status and output as :func:`run`, without a new
    interpreter. Use :func:`run` where the process itself is under test."""
    import contextlib
    import io

    from bench.cli import main

    out, err, here = io.StringIO(), io.StringIO(), Path.cwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(list(args))
            except SystemExit as e:  # argparse's own errors
                code = e.code if isinstance(e.code, int) else 2
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(["bench", *args], code, out.getvalue(), err.getvalue())


def bench_here(*args: str, check: bool = True, cwd: Path | None = None
               ) -> subprocess.CompletedProcess:
    """:func:`bench` in this process (:func:`cli`): for runs whose rows, files and messages
    are under test, not the process; episodes still run in the pool's own workers."""
    r = cli(*args, cwd=cwd)
    return _succeeded(r, args) if check else r
