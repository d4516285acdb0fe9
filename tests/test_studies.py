"""Training studies: variants trained into one tree, reported with IQM and P(improvement)."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from agents.multiseed import train_jobs
from agents.studies import load_study, study_jobs, write_manifest
from bench.cli import main
from bench.errors import BenchError
from bench.harness.study_record import Study, Variant
from bench.workflows.studies import make_study

TINY = ["learning_starts=100", "eval.freq=200", "eval.episodes=2", "buffer_size=1000",
        "n_envs=2", "batch_size=16", "net_arch=[16]"]


def test_a_study_record_reads_back_what_was_written_and_refuses_a_newer_one(tmp_path):
    write_manifest("ablation", [0, 2], tmp_path, 300)
    write_manifest("ablation", [1], tmp_path, 300)  # seeds merge with the earlier runs
    from bench.analysis.studies import read_study

    got = read_study(tmp_path, "ablation")
    assert got.seeds == (0, 1, 2) and got.steps == 300 and got.baseline == "eddpg"
    assert got.variants == load_study("ablation").variants
    path = tmp_path / "ablation" / "study.json"
    data = json.loads(path.read_text())
    assert data["schema_version"] == 2 and data["variants"]["no-per"]["set"] == ["per=false"]
    data["schema_version"] = 3
    path.write_text(json.dumps(data))
    with pytest.raises(BenchError, match=r"schema_version 3.*upgrade"):
        read_study(tmp_path, "ablation")
    data.pop("schema_version")  # a record from before the version was written
    path.write_text(json.dumps(data))
    assert read_study(tmp_path, "ablation").seeds == (0, 1, 2)


def test_every_shipped_study_loads_and_names_its_baseline():
    for name in ("ablation", "transfer", "motion", "recipe", "competence", "ablation-strong"):
        s = load_study(name)
        assert s.baseline in s.variants and s.levels
    valid = "valid: ablation, ablation-strong, competence, motion, recipe, transfer"
    with pytest.raises(BenchError, match=f"unknown study 'nope'; {valid}"):
        load_study("nope")
    with pytest.raises(BenchError, match="unknown variant"):
        study_jobs("ablation", [0], __import__("pathlib").Path("x"), variants=["nope"])


@pytest.mark.parametrize("argv, pattern", [
    (["train", "--study", "ablation"], "--study needs --seeds"),
    (["train", "--study", "ablation", "--seeds", "0", "--set", "per=false"], "--set does not"),
    (["train", "--agent", "ddpg", "--study", "ablation"], "--agent A or --study NAME"),
    (["train", "--study", "ablation", "--seeds", "0", "--steps", "0"], "--steps must be > 0"),
])
def test_study_command_line_errors(argv, pattern, capsys):
    assert main(argv) == 2
    assert pattern in capsys.readouterr().err


def test_a_second_command_after_bench_list_in_one_process(capsys):
    """Importing bench.cli.list once shadowed the builtin list() in bench.cli."""
    assert main(["list", "suites"]) == 0
    assert main(["train", "--agent", "ddpg", "--study", "ablation"]) == 2
    assert "--agent A or --study NAME" in capsys.readouterr().err


def test_worst_attacked_level_is_each_seeds_own_minimum():
    from bench.analysis.studies import WORST, study_md, with_worst

    g = pd.DataFrame({"variant": ["a"] * 6, "seed": [0, 0, 0, 1, 1, 1], "split": ["suite"] * 6,
                      "level": ["clean", "x", "y"] * 2,
                      "success": [0.1, 0.9, 0.4, 0.2, 0.3, 0.8], "collision": [0.0] * 6,
                      "phantom_contact": [0.0] * 6})
    gw, extra = with_worst(g, ["x", "y"])
    assert extra == [WORST]  # the clean level is not an attack
    assert gw[gw["level"] == WORST]["success"].tolist() == [0.4, 0.3]
    assert with_worst(g, ["x"])[1] == []  # one attacked level: that column is the worst
    study = Study("s", "", ("x", "y"), "a", {"a": Variant("ddpg")})
    md = study_md(g, study, "h", ["x", "y"])
    assert f"| clean | x | y | {WORST} |" in md and "| a | 2 | 15 [10, 20] |" in md
    md = study_md(g[g["seed"] == 0], study, "h", ["x", "y"])
    assert "| a | 1 | 10 | 90 | 40 | 40 |" in md  # one seed: the point, no [lo, hi]
    md = study_md(g, study, "h", ["x", "y"], "abl")
    heads = [ln for ln in md.splitlines() if ln.startswith("### ")]
    assert heads[0] == "### `abl`, suite seeds: success %" and len(set(heads)) == len(heads)


def test_study_trains_variants_and_reports_every_seed(tmp_path, capsys):
    root = tmp_path / "runs"
    jobs = study_jobs("ablation", [0, 1], root, steps=300, variants=["eddpg", "no-per"],
                      extra=TINY)
    # eddpg is the shipped agent: only no-per is trained
    assert [j.label for j in jobs] == ["no-per seed 0", "no-per seed 1"]
    assert jobs[0].overrides[0] == "per=false"
    train_jobs(jobs, workers=1)
    write_manifest("ablation", [0, 1], root, 300)
    res = make_study("ablation", runs=root, episodes=4, out=tmp_path / "paper",
                     run_dir=tmp_path / "run", workers=1, force=False, progress=False,
                     allow_dirty=True)  # this checkout may be mid-edit; the next test checks
    table = pd.read_csv(tmp_path / "paper" / "ablation.csv")
    assert res["rows"] == len(table)
    assert set(table["variant"]) == {"eddpg", "no-per", "ddpg"}  # the untrained two skipped
    mine = table[table["variant"] == "no-per"]
    assert len(mine) == 2 * 2 * 2  # seeds x splits x levels
    suite = table[table["split"] == "suite"]
    assert (suite.groupby(["variant", "level"])["episodes"].sum() == 4).all()
    for (v, s), g in mine[mine["split"] == "validation"].groupby(["variant", "seed"]):
        card = json.loads((root / "ablation" / v / f"seed{s}" / "card.json").read_text())
        clean = g[g["level"] == "clean"]["success"].iloc[0]
        assert clean == pytest.approx(card["validation"]["clean"]["success"])
    md = (tmp_path / "paper" / "ablation.md").read_text()
    assert "### `ablation`, suite seeds: success %" in md
    assert "### `ablation`, validation seeds: collision %" in md
    assert "### `ablation`, suite seeds: P(success > baseline)" in md
    assert "| no-per | eddpg | " in md
    assert (tmp_path / "paper" / "ablation.png").exists()
    # a seed still training (or interrupted) is not an agent yet: left out, and named
    seed2 = root / "ablation" / "no-per" / "seed2"
    seed2.mkdir()
    for f in ("actor.safetensors", "card.json"):
        (seed2 / f).write_bytes((root / "ablation" / "no-per" / "seed1" / f).read_bytes())
    for card in ({"complete": False, "steps": 200},
                 {"complete": True, "interrupted": True, "steps": 200}):
        (seed2 / "card.json").write_text(json.dumps(card))
        make_study("ablation", runs=root, episodes=4, out=tmp_path / "paper2",
                   run_dir=tmp_path / "run2", workers=1, force=True, progress=False,
                   allow_dirty=True)
        again = pd.read_csv(tmp_path / "paper2" / "ablation.csv")
        assert set(again[again["variant"] == "no-per"]["seed"]) == {0, 1}
        assert "no-per: left out seed2 (training not finished" in capsys.readouterr().err


def test_a_reused_variant_is_not_retrained_and_reads_the_other_study(tmp_path):
    from agents.studies import _check_from, studies
    from agents.studies import load_study as load_definition
    from bench.analysis.studies import variant_dir

    assert [j.label for j in study_jobs("transfer", [0], tmp_path)] == [
        "static seed 0", "random seed 0", "leapfrog seed 0"]  # onpath shipped, none reused
    folder, params = variant_dir(load_definition("transfer"), tmp_path, "none")
    assert folder == (tmp_path / "ablation" / "no-adversarial").resolve()
    assert params == {"checkpoint_dir": str(folder)}
    known = studies()
    for spec, pattern in [
        ({"agent": "eddpg", "from": "ablation/nope"}, "names no variant"),
        ({"agent": "eddpg", "from": "ablation/eddpg"}, "not a shipped or reused one"),
        ({"agent": "eddpg", "set": ["per=false"], "from": "ablation/no-adversarial"},
         "another recipe"),
    ]:
        with pytest.raises(BenchError, match=pattern):
            _check_from(known, "transfer", "x", Variant.from_json(spec, "x"))


def test_shipped_variant_is_not_trained_and_loads_the_shipped_seeds(tmp_path):
    from agents.checkpoint import shipped_dir
    from agents.studies import load_study as load_definition
    from bench.analysis.studies import variant_dir

    assert study_jobs("motion", [0], tmp_path) == []  # shipped, or the recipe study's runs
    labels = [j.label for j in study_jobs("recipe", [0], tmp_path)]
    assert labels == ["ddpg-8env seed 0", "eddpg-8env seed 0", "eddpg-600k seed 0"]
    study = load_definition("motion")
    folder, params = variant_dir(study, tmp_path, "eddpg-motion")
    assert folder == shipped_dir("eddpg-motion") and params == {}
    folder, params = variant_dir(study, tmp_path, "eddpg-8env")  # from: recipe/eddpg-8env
    assert params == {"checkpoint_dir": str(tmp_path.resolve() / "recipe" / "eddpg-8env")}


def test_a_study_with_nothing_to_train_says_where_its_variants_come_from(tmp_path, capsys):
    assert main(["train", "--study", "motion", "--seeds", "0", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "0 runs" in out and "eddpg-8env (from recipe/eddpg-8env)" in out
    assert "eddpg-motion (shipped)" in out


def test_study_report_refuses_uncommitted_code(monkeypatch, tmp_path):
    import bench.workflows.paper as paper

    monkeypatch.setattr(paper, "dirty_code", lambda: ["agents/train.py"])
    with pytest.raises(BenchError, match=r"uncommitted changes .*agents/train\.py.*--allow-dirty"):
        make_study("ablation", runs=tmp_path, episodes=4, out=tmp_path / "p", run_dir=None,
                   workers=1, force=False, progress=False)
    assert not (tmp_path / "p").exists()
