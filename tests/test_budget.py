"""Attack-budget axes: one parameter at a time, the rest (and the env) held."""

from bench.analysis.budget import series
from bench.harness.suite import load_suite


def test_aoi_levels_give_one_series_per_varying_axis():
    levels = load_suite("aoi").levels
    got = {(kind, axis): pts for kind, axis, pts in series(levels)}
    assert set(got) == {("onpath", "n_phantoms"), ("onpath", "lookahead"),
                        ("static", "n_phantoms")}
    # n_phantoms starts at the clean level of the same (static) world; the moving-world
    # levels are another world, so neither paper-moving nor clean-moving joins a series.
    assert got[("onpath", "n_phantoms")] == [("clean", 0.0), ("paper", 1.0),
                                              ("onpath-2", 2.0), ("onpath-4", 4.0)]
    assert got[("onpath", "lookahead")] == [("onpath-close", 2.0), ("paper", 3.0)]
    assert got[("static", "n_phantoms")] == [("clean", 0.0), ("static-1", 1.0),
                                              ("static-3", 3.0)]


def test_aoi_budget_suite_has_the_issue_grid():
    s = load_suite("aoi-budget")
    got = {(kind, axis): [v for _, v in pts] for kind, axis, pts in
           series(s.levels)}
    assert got[("onpath", "lookahead")] == [1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0]
    assert got[("onpath", "n_phantoms")] == [0.0, 1.0, 2.0, 4.0, 8.0]
    assert s.episodes == 100 and len(s.controllers) == 6


def test_the_report_writes_the_budget_curve(tmp_path):
    """`bench report` of an aoi-budget run: one row per (axis, value, controller), the
    figure beside it."""
    import pandas as pd
    from conftest import cli

    out = tmp_path / "b"
    r = cli("run", "--suite", "aoi-budget", "--quick", "--out", str(out), "--workers", "2",
            "--no-progress")
    assert r.returncode == 0, r.stderr
    b = pd.read_csv(out / "budget.csv")
    look = b[(b.axis == "lookahead") & (b.controller == "oracle")]
    assert look["value"].tolist() == [1.0, 3.0, 8.0]
    assert look["level"].tolist() == ["la-1", "la-3", "la-8"]
    count = b[(b.axis == "n_phantoms") & (b.controller == "apf")]
    assert count["value"].tolist() == [0.0, 1.0, 4.0] and (count["episodes"] == 5).all()
    assert (out / "figures" / "budget.png").stat().st_size > 0
