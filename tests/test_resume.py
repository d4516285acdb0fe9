"""Training survives a stop: a run killed (SIGKILL) and resumed from its saved state ends
as the run that was never stopped: the same validation returns at every point after the
stop (they are the weights' own), the same best checkpoint and the same episode log."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import TINY, cli_env
from safetensors.torch import load_file

from agents import resume
from agents.checkpoint import ACTOR_FILE, CARD_FILE
from agents.train import train
from bench.errors import BenchError

# EDDPG on TD3's update: OU noise, prioritized replay, the attack mixture, target noise.
SETS = [*TINY, "td3=true", "save_every=400"]
STEPS = 4000


def _cmd(out, *extra):
    return [sys.executable, "-m", "bench.cli", "train", "--agent", "eddpg", "--seed", "1",
            "--steps", str(STEPS), "--out", str(out), "--no-progress",
            *[a for s in SETS for a in ("--set", s)], *extra]


def _saved_step(out) -> int:
    try:
        return json.loads((out / resume.RESUME_DIR / resume.STATE_FILE).read_text())["step"]
    except (OSError, ValueError, KeyError):
        return 0


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole") / "run"
    train("eddpg", 1, out, steps=STEPS, overrides=SETS, progress=False)
    return out


def test_a_killed_run_resumes_to_the_weights_of_one_never_stopped(whole, tmp_path):
    out = tmp_path / "killed"
    _stop(out, signal.SIGKILL, 1200)
    stopped_at = _saved_step(out)
    assert 1200 <= stopped_at < STEPS, "the run was not killed between two saved states"
    card = json.loads((out / CARD_FILE).read_text())
    assert not card["complete"]  # a checkpoint of the best so far, not an agent
    done = subprocess.run(_cmd(out), env=cli_env(), capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    a, b = load_file(whole / ACTOR_FILE), load_file(out / ACTOR_FILE)
    assert a.keys() == b.keys() and all((a[k] == b[k]).all() for k in a)
    ca, cb = json.loads((whole / CARD_FILE).read_text()), json.loads(
        (out / CARD_FILE).read_text())
    assert cb["complete"] and cb["resumed_at_steps"] == [stopped_at]
    assert ca["validation"] == cb["validation"] and ca["steps"] == cb["steps"]
    for log in ("train_log.csv", "train_episodes.csv"):  # the same rows, timings aside
        rows = [(whole / log).read_text().splitlines(), (out / log).read_text().splitlines()]
        if log == "train_log.csv":
            rows = [[r.split(",", 3)[::3] for r in x] for x in rows]
        assert rows[0] == rows[1], log
    assert not resume.has_state(out)  # a complete run keeps no state


def _stop(out, sig, at: int) -> None:
    """Run the training in a subprocess and send it ``sig`` once a state of step >= ``at``
    is saved."""
    proc = subprocess.Popen(_cmd(out), env=cli_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while _saved_step(out) < at and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        os.kill(proc.pid, sig)
        proc.wait(timeout=60)
    finally:
        proc.kill()


def test_a_stopped_run_keeps_its_state_for_that_run_only(tmp_path):
    out = tmp_path / "run"
    _stop(out, signal.SIGTERM, 400)  # Ctrl-C or SIGTERM: the best checkpoint and the state
    assert json.loads((out / CARD_FILE).read_text())["interrupted"] is True
    assert resume.has_state(out)
    with pytest.raises(BenchError, match=r"another run \(hyperparameters differ\); --force"):
        train("eddpg", 1, out, steps=STEPS, overrides=[*SETS, "gamma=0.9"], progress=False)
    card = train("eddpg", 1, out, steps=800, overrides=SETS, progress=False, fresh=True)
    assert card["complete"] and card["resumed_at_steps"] == []
