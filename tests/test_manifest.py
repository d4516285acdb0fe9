"""The run manifest record: written with its schema version, read back the same, older
records read in one place, a newer or damaged one refused in one line."""

from __future__ import annotations

import json

import pytest

from bench.errors import BenchError
from bench.harness.manifest import SCHEMA_VERSION, RunManifest, RunStatus
from bench.harness.runner import run_suite
from bench.harness.suite import load_suite


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("m") / "run"
    suite = load_suite("smoke")
    run_suite(suite, out, workers=1, progress=False)
    return out / "manifest.json", suite


def test_a_manifest_is_written_with_its_version_and_reads_back_the_same(written):
    path, suite = written
    raw = json.loads(path.read_text())
    assert raw["schema_version"] == SCHEMA_VERSION
    m = RunManifest.load(path)
    assert m.status is RunStatus.COMPLETE and m.suite.hash == suite.hash == m.suite_hash
    assert json.loads(json.dumps(m.to_json())) == raw  # the file is exactly the record
    assert m.git_commit == raw["git_commit"] and m.runs[0].tasks_todo == raw["tasks"]


def test_a_record_without_a_version_is_the_first_version(written):
    path, _ = written
    raw = json.loads(path.read_text())
    raw.pop("schema_version")
    raw.pop("controller_provenance")  # older still: weights were not recorded
    m = RunManifest.from_json(raw)
    assert m.controller_provenance is None and m.schema_version == SCHEMA_VERSION


@pytest.mark.parametrize("change, message", [
    (lambda d: d.update(schema_version=SCHEMA_VERSION + 1), "upgrade it"),
    (lambda d: d.pop("suite_hash"), "is damaged: KeyError"),
    (lambda d: d["suite"].pop("levels"), "its suite cannot be read"),
    (lambda d: d.update(status="paused"), "is damaged: ValueError"),
])
def test_a_newer_or_damaged_manifest_is_one_line(written, change, message):
    path, _ = written
    raw = json.loads(path.read_text())
    change(raw)
    with pytest.raises(BenchError, match=message) as e:
        RunManifest.from_json(raw, "m.json")
    assert "\n" not in str(e.value)


def test_a_recorded_suite_reads_without_its_plugins(written):
    """A report on a run stays readable where a plugin it used is not installed."""
    path, _ = written
    raw = json.loads(path.read_text())
    raw["suite"]["controllers"].append({"name": "gone", "spec": "not_installed:Planner",
                                        "params": {}})
    m = RunManifest.from_json(raw)
    assert m.suite.controllers[-1].spec == "not_installed:Planner"
