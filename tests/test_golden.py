"""No change of results: a small suite over every built-in controller and attack kind (and
a moving-obstacle world) reproduces, row for row, a recorded ``episodes.csv`` (wall-clock
columns excepted; the defense and tamper columns added after the recording are checked to
hold their no-defense values). When the learned agents' rows had to change (exact fixed-
point actor inference, more shipped seeds) only those rows were re-recorded; CHANGELOG.md
says when."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from bench.harness.rows import (
    DETECTION_COLUMNS,
    NO_DEFENSE,
    NO_TAMPER,
    TAMPER_COLUMNS,
    TIMING_COLUMNS,
)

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
    # Columns added since the recording (the defense's, the tampering's): the values of
    # a run without a defense and without hidden or shifted obstacles.
    added = [c for c in got.columns if c not in want.columns]
    assert added == [*(c for c in DETECTION_COLUMNS if c not in TIMING_COLUMNS),
                     *TAMPER_COLUMNS]
    for c in added:
        v = {**NO_DEFENSE, **NO_TAMPER}[c]
        assert (got[c].isna().all() if v != v else (got[c] == v).all()), c
    assert [c for c in got.columns if c in want.columns] == list(want.columns)
    pd.testing.assert_frame_equal(got[list(want.columns)], want, check_exact=True)
