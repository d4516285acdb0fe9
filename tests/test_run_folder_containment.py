"""A results folder from someone else is data: nothing read or written through it lands
outside it. Symbolic links in it are refused (never followed), every output is written
as a new file renamed into place, and names read from its files that become file names
are checked by the suite's name rule."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest
from conftest import SMALL_ENV, bench_here, cli, one_line_error, suite_file

SUITE = f"""\
name: shared
episodes: 2
env: {SMALL_ENV}
controllers: [apf]
levels: [{{label: clean}}, {{label: paper, attack: onpath}}]
"""


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("shared")
    out = tmp / "run"
    bench_here("run", "--suite", str(suite_file(tmp, SUITE)), "--out", str(out), "--workers",
               "1", "--no-progress")
    return out


@pytest.fixture
def run_copy(finished, tmp_path) -> Path:
    dst = tmp_path / "downloaded"
    shutil.copytree(finished, dst)
    return dst


def test_a_table_that_is_a_link_to_a_file_elsewhere_is_refused_and_the_file_kept(run_copy,
                                                                                  tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    (run_copy / "summary.csv").unlink()
    (run_copy / "summary.csv").symlink_to(victim)
    one_line_error(cli("report", str(run_copy)), r"summary\.csv is a symbolic link")
    assert victim.read_text() == "precious\n"


def test_a_dangling_link_is_not_created_through(run_copy, tmp_path):
    """The .pth case: a link to a file that does not exist yet, in a folder Python reads
    at start-up; the report must not create it."""
    site = tmp_path / "site-packages"
    site.mkdir()
    (run_copy / "table1.md").unlink()
    (run_copy / "table1.md").symlink_to(site / "evil.pth")
    one_line_error(cli("report", str(run_copy)), r"table1\.md is a symbolic link")
    assert not (site / "evil.pth").exists()


def test_a_figures_folder_that_is_a_link_is_refused_and_its_target_untouched(run_copy,
                                                                              tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.rmtree(run_copy / "figures")
    (run_copy / "figures").symlink_to(elsewhere, target_is_directory=True)
    one_line_error(cli("report", str(run_copy)), r"figures is a symbolic link")
    assert list(elsewhere.iterdir()) == []


def test_resuming_into_a_folder_with_a_link_is_refused(run_copy, tmp_path):
    target = tmp_path / "shards-elsewhere"
    shutil.move(run_copy / "shards", target)
    (run_copy / "shards").symlink_to(target, target_is_directory=True)
    before = sorted(p.name for p in target.iterdir())
    one_line_error(cli("run", "--suite", str(suite_file(tmp_path, SUITE)), "--out",
                       str(run_copy), "--resume", "--no-progress"), r"shards is a symbolic link")
    assert sorted(p.name for p in target.iterdir()) == before


def test_a_cell_name_that_climbs_out_of_the_folder_is_a_one_line_error(run_copy, tmp_path):
    rows = list(csv.DictReader((run_copy / "episodes.csv").open()))
    rows[1]["controller"] = "../../sibling/x"
    with (run_copy / "episodes.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    for args in (["report", str(run_copy), "--failures", "1"],
                 ["replay", str(run_copy), "--controller", "apf", "--level", "paper"]):
        one_line_error(cli(*args), r"episodes\.csv: row 3, column controller: "
                                   r"'\.\./\.\./sibling/x' is not a name")
    assert not (tmp_path / "sibling").exists()


def test_a_shard_whose_task_climbs_out_is_a_one_line_error(run_copy, tmp_path):
    shard = sorted((run_copy / "shards").glob("*.json"))[0]
    data = json.loads(shard.read_text())
    data["task"] = "../../outside/x"
    shard.write_text(json.dumps(data))
    one_line_error(cli("replay", str(run_copy), "--controller", "apf", "--level", "clean",
                       "--out", str(tmp_path / "r.gif")), r"is not a task id")


def test_every_output_is_renamed_into_place_over_what_was_there(run_copy):
    """A report replaces its files (a new inode), it does not write into the old ones."""
    before = {p.name: p.stat().st_ino for p in run_copy.glob("*.csv")}
    before.update({p.name: p.stat().st_ino for p in (run_copy / "figures").glob("*.png")})
    bench_here("report", str(run_copy))
    after = {p.name: p.stat().st_ino for p in run_copy.glob("*.csv")}
    after.update({p.name: p.stat().st_ino for p in (run_copy / "figures").glob("*.png")})
    rewritten = [n for n in before if n != "episodes.csv"]
    assert rewritten and all(after[n] != before[n] for n in rewritten), (before, after)


def test_a_run_s_files_are_readable_as_the_umask_allows(finished):
    """Collaborators on a shared machine read the main result (umask 022 -> 0644), as
    with any file a program writes; the temporary file's 0600 is not kept."""
    import os

    mask = os.umask(0o022)
    os.umask(mask)
    want = 0o666 & ~mask
    for name in ("episodes.csv", "manifest.json", "summary.csv", "table1.md"):
        assert (finished / name).stat().st_mode & 0o777 == want, name
    shard = next((finished / "shards").glob("*.json"))
    assert shard.stat().st_mode & 0o777 == want


def test_a_finished_run_leaves_no_lock_file(finished):
    assert not (finished / "run.lock").exists()


def test_a_row_with_a_cell_too_many_is_a_one_line_error(run_copy):
    text = (run_copy / "episodes.csv").read_text().splitlines()
    text[1] += ",extra"  # the first data row: pandas would shift every column by one
    (run_copy / "episodes.csv").write_text("\n".join(text) + "\n")
    one_line_error(cli("report", str(run_copy)),
                   r"episodes\.csv is damaged: a row has more cells than the header")


def test_an_export_to_a_path_that_cannot_be_written_is_a_one_line_error(finished, tmp_path):
    blocker = tmp_path / "a-file"  # a file where a folder should be: root cannot either
    blocker.write_text("")
    one_line_error(cli("export", str(finished), "--ompl-db", str(blocker / "x" / "a.db")),
                   r"cannot write the database .*a\.db")


@pytest.mark.parametrize(("column", "value", "why"), [
    ("outcome", "banana", "is not an outcome; valid: success"),
    ("real_collision", "maybe", "is not True or False"),
    ("return", "abc", "is not a number"),
    ("steps", "1e308", "is beyond 1e"),
    ("path_length", "1e400", "is not finite"),
    ("steps", "-5", "is below -1"),
    ("phantom_contacts", "1.5", "is not an integer"),
    ("attack", "=HYPERLINK(1)", "is not a name or module:Class"),
])
def test_every_cell_is_read_by_its_declared_type(run_copy, column, value, why):
    rows = list(csv.DictReader((run_copy / "episodes.csv").open()))
    rows[2][column] = value
    with (run_copy / "episodes.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    one_line_error(cli("report", str(run_copy)),
                   rf"episodes\.csv: row 4, column {column}: .* {why}")


def test_reading_a_folder_imports_no_module_its_manifest_names(run_copy, tmp_path):
    """A downloaded folder's manifest naming ``module:Class`` controllers: report and
    export read the data, they do not import the module (which would run its code)."""
    from conftest import run

    plugins = tmp_path / "plugins"
    plugins.mkdir()
    marker = tmp_path / "IMPORTED"
    (plugins / "evilmod.py").write_text(f"open({str(marker)!r}, 'w').close()\n"
                                        "class Thing:\n    pass\n")
    man = json.loads((run_copy / "manifest.json").read_text())
    man["suite"]["controllers"][0]["spec"] = "evilmod:Thing"
    (run_copy / "manifest.json").write_text(json.dumps(man))
    for args in (["report", str(run_copy)],
                 ["export", str(run_copy), "--ompl-db", str(tmp_path / "a.db")]):
        r = run(*args, extra_path=plugins)
        assert r.returncode == 0, r.stderr[-2000:]
        assert not marker.exists(), f"bench {args[0]} imported a module the folder names"


def test_a_huge_box_in_a_figure_is_cut_to_the_drawing_limit():
    """A hand-made trajectory file with a 1e9 m phantom: the scene is drawn in moments
    (uncut, matplotlib's hatching of it runs for many minutes)."""
    import subprocess
    import sys

    code = ("import numpy as np; from bench.env.render import draw_world; "
            "img = draw_world(100.0, np.zeros((0, 4)), np.array([[-1e9, -1e9, 1e9, 1e9]]), "
            "np.zeros((0, 2)), np.array([10.0, 10.0]), np.array([40.0, 40.0]), 1.0, "
            "(10.0, 10.0, 0.0)); print(img.shape)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "(500, 500, 3)", r.stderr[-2000:]
