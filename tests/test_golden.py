"""No change of results: a small suite over every built-in controller and attack kind (and
a moving-obstacle world) reproduces, row for row and column for column, a recorded
``episodes.csv`` (wall-clock columns excepted). CHANGELOG.md says when rows had to be
re-recorded and why."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from bench.harness.rows import TIMING_COLUMNS

DATA = Path(__file__).resolve().parent / "data"


@pytest.mark.parametrize("suite", ["golden", "golden-moving"])
def test_rows_match_the_recorded_run(tmp_path: Path, suite: str) -> None:
    out = tmp_path / suite
    r = subprocess.run([sys.executable, "-m", "bench.cli", "run", "--suite",
                        str(DATA / f"{suite}.yaml"), "--out", str(out), "--workers", "2",
                        "--no-progress", "--no-report"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    got = pd.read_csv(out / "episodes.csv", keep_default_na=False, na_values=[""])
    want = pd.read_csv(DATA / f"{suite}_episodes.csv", keep_default_na=False, na_values=[""])
    got = got.drop(columns=list(TIMING_COLUMNS))
    assert list(got.columns) == list(want.columns)
    pd.testing.assert_frame_equal(got, want, check_exact=True)
