"""``bench export RUN --ompl-db FILE``: the run as OMPL's benchmark database, read back by
SQLite and by Planner Arena's own loader and plot functions, episode for episode."""

from __future__ import annotations

import sqlite3

import pandas as pd
import polars as pl
import pytest
from conftest import bench_here, cli, one_line_error
from plannerarena.database import load_database
from plannerarena.performance import boxplot, enums_plot

from bench.analysis.arena import RUN_ATTRIBUTES


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    root = tmp_path_factory.mktemp("arena")
    out, db = root / "run", root / "run.db"
    bench_here("run", "--suite", "smoke", "--defenses", "none,consistency", "--out", str(out),
          "--workers", "2", "--no-progress", "--no-report")
    r = cli("export", str(out), "--ompl-db", str(db))
    assert r.returncode == 0, r.stderr
    return pd.read_csv(out / "episodes.csv"), db, r.stdout


def test_the_export_round_trips_episode_counts_and_outcomes(exported):
    df, db, stdout = exported
    with sqlite3.connect(db) as con:
        runs = pd.read_sql(
            "SELECT p.name AS planner, e.name AS level, e.defense, r.episode, e2.description "
            "AS outcome, r.solved, r.steps FROM runs r JOIN plannerConfigs p ON r.plannerid = "
            "p.id JOIN experiments e ON r.experimentid = e.id JOIN enums e2 ON e2.name = "
            "'status' AND e2.value = r.status", con)
        tables = {n for (n,) in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    assert {"experiments", "plannerConfigs", "enums", "runs", "progress"} <= tables
    assert len(runs) == len(df) and f"{len(df)} runs" in stdout
    got = runs.sort_values(["planner", "level", "episode"]).reset_index(drop=True)
    want = df.sort_values(["controller", "level", "episode"]).reset_index(drop=True)
    assert list(got["planner"]) == list(want["controller"])
    assert list(got["outcome"]) == list(want["outcome"])
    assert list(got["solved"].astype(bool)) == list(want["outcome"] == "success")
    assert list(got["steps"]) == list(want["steps"])
    assert set(got["defense"]) == {"none", "consistency"}


def test_planner_arena_loads_it_and_plots_from_it(exported, tmp_path):
    df, db, _ = exported
    data = load_database(db)
    assert data["problem_names"] == list(dict.fromkeys(df["level"]))
    assert {"attack", "defense"} <= set(data["parameters"])
    assert {"solved", "status", "time", "path length", "barn score"} <= set(data["attributes"])
    counts = data["runs"].group_by(["planner", "experiment"]).len()
    want = df.groupby(["controller", "level"]).size()
    assert len(counts) == len(want)
    for r in counts.iter_rows(named=True):
        assert r["len"] == want[(str(r["planner"]), r["experiment"])]
    paper = data["runs"].filter(pl.col("experiment") == "paper")
    status = data["enums"].filter(pl.col("name") == "status")
    for name, plot in (("status", enums_plot(paper, status, "")),
                       ("length", boxplot(paper, "path length", "", "o", False))):
        png = tmp_path / f"{name}.png"
        plot.save(png, width=4, height=3, dpi=60, verbose=False)
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_every_run_attribute_is_a_typed_column(exported):
    _, db, _ = exported
    with sqlite3.connect(db) as con:
        types = {r[1]: r[2] for r in con.execute("PRAGMA table_info(runs)")}
        nulls = con.execute("SELECT COUNT(*) FROM runs WHERE detect_tpr IS NULL").fetchone()[0]
    for name, (kind, _) in RUN_ATTRIBUTES.items():
        assert types[name] == ("INTEGER" if kind == "ENUM" else kind), name
    assert types["solved"] == "BOOLEAN" and types["time"] == "REAL"
    assert nulls > 0  # no defense, no phantoms: NaN rates are NULL, not a number


def test_a_folder_that_is_not_a_run_is_a_one_line_error(tmp_path):
    one_line_error(cli("export", str(tmp_path), "--ompl-db", str(tmp_path / "x.db")),
                   "has no episodes.csv")
    one_line_error(cli("export", str(tmp_path / "nope"), "--ompl-db", "x.db"), "not a folder")
