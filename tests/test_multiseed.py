"""``bench train --seeds``: seeds in parallel, each an ordinary run, resumable per seed."""

from __future__ import annotations

import contextlib
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import TINY, cli, one_line_error, run
from safetensors.numpy import load_file

from agents.checkpoint import ACTOR_FILE
from agents.multiseed import parse_seeds
from agents.seedrun import SeedRun, SeedState
from agents.train import train
from bench.errors import BenchError

SETS = [a for t in TINY for a in ("--set", t)]


def test_seed_lists():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("3,1,1-2") == [1, 2, 3]
    for bad in ("a-b", "4-2", "-1", ""):
        with pytest.raises(BenchError, match="--seeds"):
            parse_seeds(bad)


def test_seeds_train_in_parallel_like_single_runs_and_resume(tmp_path):
    root = tmp_path / "many"
    r = run("train", "--agent", "ddpg", "--seeds", "0-1", "--workers", "2", "--steps", "600",
            "--out", str(root), *SETS)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["trained"] == [0, 1]
    assert "seed 1: done" in r.stdout and "seed 0: done" in r.stdout
    assert all(SeedRun(root / f"seed{s}").state() is SeedState.DONE for s in (0, 1))
    assert (root / "seed0" / "train.log").exists()
    # The same weights as that seed trained alone.
    train("ddpg", 1, tmp_path / "alone", steps=600, overrides=TINY, progress=False)
    a, b = load_file(str(root / "seed1" / ACTOR_FILE)), load_file(str(tmp_path / "alone" /
                                                                      ACTOR_FILE))
    assert all(np.array_equal(a[k], b[k]) for k in a)
    # Run again: nothing to do; a lost seed is trained again, the other kept.
    (root / "seed0" / "card.json").unlink()
    r = run("train", "--agent", "ddpg", "--seeds", "0-1", "--steps", "600", "--out",
            str(root), *SETS)
    assert r.returncode == 0, r.stderr
    assert "seed 1: already trained" in r.stdout
    assert json.loads(r.stdout.strip().splitlines()[-1])["trained"] == [0]


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc (Linux)")
def test_a_worker_stops_when_its_driver_is_killed(tmp_path):
    """SIGKILL the driver: its worker stops within seconds, as an interrupted run, and
    exits without starting the job queued behind it."""
    import os
    import signal
    import subprocess
    import sys
    import time

    root, workers = tmp_path / "orphan", []
    card = root / "seed0" / "card.json"
    driver = subprocess.Popen([sys.executable, "-m", "bench.cli", "train", "--agent", "ddpg",
                               "--seeds", "0-1", "--steps", "10000000", "--out", str(root),
                               "--no-progress", *SETS], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while not card.exists() and time.monotonic() < deadline:  # the first validation
            time.sleep(0.5)
        assert card.exists(), "the worker never started training"
        workers = [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit()
                   and _ppid(p) == driver.pid and "spawn_main" in _cmdline(p)]
        assert len(workers) == 1
        os.kill(driver.pid, signal.SIGKILL)
        driver.wait(timeout=10)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            with contextlib.suppress(ValueError, OSError):  # a card mid-write
                if json.loads(card.read_text()).get("interrupted"):
                    break
            time.sleep(0.5)
        got = json.loads(card.read_text())
        assert got["interrupted"] is True and got["steps"] < 10_000_000
        assert SeedRun(root / "seed0").state() is SeedState.PARTIAL  # trained again by the next run
        worker = Path(f"/proc/{workers[0]}")
        deadline = time.monotonic() + 30
        while worker.exists() and _state(worker) != "Z" and time.monotonic() < deadline:
            time.sleep(0.2)  # and the worker is gone, not waiting for a next job
        assert not worker.exists() or _state(worker) == "Z"
        assert SeedRun(root / "seed1").state() is SeedState.TODO  # the queued seed never started
    finally:
        driver.kill()
        for pid in workers:  # only a failing run leaves one behind
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)


def _stat(proc: Path) -> list[str]:
    """The fields of /proc/PID/stat after the command name: state, ppid, ..."""
    with contextlib.suppress(OSError):
        return (proc / "stat").read_text().rsplit(")", 1)[1].split()
    return ["?", "-1"]


def _ppid(proc: Path) -> int:
    return int(_stat(proc)[1])


def _state(proc: Path) -> str:
    return _stat(proc)[0]


def _cmdline(proc: Path) -> str:
    with contextlib.suppress(OSError):
        return (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode()
    return ""


def test_seeds_on_ray(tmp_path):
    if importlib.util.find_spec("ray") is None:
        pytest.skip("ray not installed")
    root = tmp_path / "ray"
    r = run("train", "--agent", "ddpg", "--seeds", "2", "--backend", "ray", "--workers", "1",
            "--steps", "600", "--out", str(root), *SETS)
    assert r.returncode == 0, r.stderr
    assert SeedRun(root / "seed2").state() is SeedState.DONE


def test_bad_multiseed_arguments_are_one_line(tmp_path):
    one_line_error(cli("train", "--agent", "ddpg", "--seeds", "3-1"),
                   r"--seeds '3-1': '3-1' is not a range")
    one_line_error(cli("train", "--agent", "ddpg", "--workers", "2"),
                   r"--workers and --backend go with --seeds")
