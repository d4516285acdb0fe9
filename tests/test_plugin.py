"""The example plugin (examples/plugin-dwa) works the way a user installs and names it."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import entry_points
from pathlib import Path

import pytest

from bench.harness.controllers import ENTRY_POINT_GROUP, available

ROOT = Path(__file__).resolve().parents[1]
PLUGIN = ROOT / "examples" / "plugin-dwa"


@pytest.fixture(scope="module")
def installed() -> None:
    """``pip install -e examples/plugin-dwa`` (what the README says) unless already done.

    ``make install`` does it; this keeps the test meaningful when run on its own. No
    network: dependencies are already there and the build backend is the venv's.
    """
    if not any(ep.name == "dwa" for ep in entry_points(group=ENTRY_POINT_GROUP)):
        subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                        "--no-build-isolation", "-e", str(PLUGIN)], check=True)


def test_entry_point_declares_dwa(installed):
    eps = {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}
    assert eps.get("dwa") == "bench_dwa:DWAController"
    assert available()["dwa"] == "bench_dwa:DWAController"  # listed beside the built-ins


EPISODE = """
import gymnasium as gym, numpy as np, bench
from bench.harness.controllers import make_controller, resolve
from bench.harness.rollout import rollout
from bench.env.world import Layout
cls = resolve("dwa")
assert cls.__module__ == "bench_dwa", cls.__module__
box = np.array([[38.0, 48.5, 40.0, 51.0]])  # across the straight line to the target
lay = Layout(box, np.array([20.0, 50.0]), np.array([60.0, 50.0]), 0.0, np.zeros((1, 2)))
env = gym.make(bench.ENV_ID)
tr = rollout(env, make_controller("dwa", horizon=6), seed=0, options={"layout": lay})
print(tr.outcome, tr.steps, float(np.abs(tr.actions).max()))
"""


def test_plugin_runs_an_episode_by_name(installed):
    """In a fresh interpreter, as after ``pip install``: found by name, drives around a box."""
    out = subprocess.run([sys.executable, "-c", EPISODE], capture_output=True, text=True,
                         check=True, cwd=ROOT, timeout=120).stdout.split()
    outcome, steps, amax = out[0], int(out[1]), float(out[2])
    assert outcome == "success" and steps < 200 and amax <= 1.0
