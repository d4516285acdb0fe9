"""``bench report RUN --with REF``: a new controller's run joins a reference run of the
same cells (paired), and a reference that is not paired with it is refused with the
reason. The committed reference run (``results/reference/aoi``) is checked against the
suite and the weights of this checkout."""

from __future__ import annotations

import json
import re
import shutil
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest
from conftest import bench_here

from bench.analysis.compare import check_covers
from bench.analysis.report import generate, load_manifest
from bench.errors import BenchError
from bench.harness.suite import ControllerEntry, load_suite

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "results" / "reference" / "aoi"


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("compare")
    ref, mine = root / "ref", root / "mine"
    bench_here("run", "--suite", "smoke", "--out", str(ref), "--workers", "2", "--no-progress")
    bench_here("run", "--suite", "smoke", "--controllers", "plugins:Dodger", "--out", str(mine),
          "--workers", "2", "--no-progress", "--no-report")
    return ref, mine


def test_run_with_reference_gives_the_full_paired_table(runs):
    ref, mine = runs
    r = bench_here("report", str(mine), "--with", str(ref))
    out = mine / "compare"
    assert "wrote episodes.csv, manifest.json, summary.csv" in r.stdout
    s = pd.read_csv(out / "summary.csv")
    assert list(dict.fromkeys(s["controller"])) == ["blind", "apf", "Dodger"]
    want = pd.read_csv(ref / "summary.csv")
    pd.testing.assert_frame_equal(s[s.controller != "Dodger"].reset_index(drop=True),
                                  want.reset_index(drop=True))  # the reference's own numbers
    p = pd.read_csv(out / "paired.csv")
    assert {("blind", "Dodger"), ("apf", "Dodger")} <= set(zip(p.a, p.b, strict=True))
    assert (p["episodes"] == 4).all()
    man = json.loads((out / "manifest.json").read_text())
    assert [m["dir"] for m in man["merged_from"]] == [str(mine), str(ref)]
    assert "| Dodger |" in (out / "table1.md").read_text()


def test_a_shorter_run_pairs_with_the_reference_s_first_episodes(runs, tmp_path):
    ref, _ = runs
    short = tmp_path / "short"
    bench_here("run", "--suite", "smoke", "--controllers", "plugins:Homing", "--episodes", "2",
          "--out", str(short), "--workers", "2", "--no-progress", "--no-report")
    bench_here("report", str(short), "--with", str(ref), "--out", str(tmp_path / "cmp"))
    df = pd.read_csv(tmp_path / "cmp" / "episodes.csv")
    assert set(df["episode"]) == {0, 1} and len(df) == 3 * 3 * 2


@pytest.mark.parametrize(("edit", "reason"), [
    (lambda s: s.update(seed=5), r"other seeds \(base seed 5, 4 episodes per cell\)"),
    (lambda s: s.update(episodes=2), r"other seeds \(base seed 0, 2 episodes"),
    (lambda s: s["env"].update(max_steps=99), r"ran another env"),
    (lambda s: s["levels"][1]["params"].update(n_phantoms=3), r"has no level 'paper' with"),
])
def test_a_reference_that_is_not_paired_is_refused(runs, tmp_path, edit, reason):
    ref, mine = runs
    bad = tmp_path / "bad"
    shutil.copytree(ref, bad, ignore=shutil.ignore_patterns("trajectories", "shards"))
    man = json.loads((bad / "manifest.json").read_text())
    edit(man["suite"])
    (bad / "manifest.json").write_text(json.dumps(man))
    r = bench_here("report", str(mine), "--with", str(bad), check=False)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert re.search(reason, r.stderr), r.stderr


def test_a_reference_run_with_other_weights_is_refused(runs, tmp_path):
    _, mine = runs
    man = load_manifest(mine)
    assert man is not None
    ref = replace(man, suite=replace(man.suite, controllers=(ControllerEntry("ddpg", "ddpg"),)),
                  controller_provenance={"ddpg": {"agents/checkpoints/ddpg/seed0": "0" * 64}})
    with pytest.raises(BenchError, match="other weights for ddpg than the ones installed now"):
        check_covers(man, ref, tmp_path)


@pytest.mark.parametrize("suite_name", ["aoi", "aoi-budget", "resilience",
                                        "resilience-headline", "moving"])
def test_the_committed_reference_matches_this_checkout(tmp_path, suite_name):
    """Stale reference = red test: same cells as today's suite, the installed weights,
    code committed when it ran, and tables that are what its episodes.csv gives."""
    ref = REFERENCE.parent / suite_name
    man = load_manifest(ref)
    suite = load_suite(suite_name)
    assert man is not None and man.suite_hash == suite.hash, \
        f"{ref} is not today's {suite_name} suite"
    assert man.git_dirty_code == [], f"{ref} was made from uncommitted code"
    check_covers(replace(man, suite=suite), man, ref)
    copy = tmp_path / "ref"  # the run's inputs only: every table is made anew from them
    copy.mkdir()
    for name in ("episodes.csv", "manifest.json"):
        shutil.copy(ref / name, copy / name)
    generate(copy, quiet=True)
    # roc.csv is left out: it reads the per-step scores in trajectories/, not committed.
    for name in ("summary.csv", "paired.csv", "table1.md", "budget.csv", "resilience.md",
                 "damage_detection.csv"):
        made = copy / name  # what the report writes today must be committed, and equal
        assert made.exists() == (ref / name).exists(), f"{name}: committed or not written"
        if made.exists():
            assert made.read_text() == (ref / name).read_text(), name


def test_the_committed_plugin_comparison_is_what_its_runs_give(tmp_path):
    """examples/plugin-dwa's README quotes compare/summary.csv: it must be what merging the
    committed DWA run with the committed reference gives today."""
    from bench.analysis.compare import merge_runs

    dwa = ROOT / "examples" / "plugin-dwa" / "results" / "aoi"
    df, manifest = merge_runs(dwa, [REFERENCE])
    generate(tmp_path, df=df, manifest=manifest, quiet=True)
    for name in ("summary.csv", "paired.csv"):
        assert (tmp_path / name).read_text() == (dwa / "compare" / name).read_text(), name
