"""The run manifest: what a ``bench run`` folder's ``manifest.json`` records of the run --
its suite, the seeds, the code and machine (:func:`bench.harness.provenance.provenance`),
what each controller loaded, and one segment per invocation (the first, each ``--resume``).

:class:`RunManifest` is the one reader and writer of that file. ``schema_version`` 2 is
the first written; a manifest without one is version 1, the same fields, read the same
way (:meth:`RunManifest.from_json` is the one place that knows about older records).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

from bench.errors import BenchError
from bench.harness.store import read_json
from bench.harness.suite import Suite, parse_suite
from bench.validation import record_version

SCHEMA_VERSION = 2
PROVENANCE_KEYS = ("git_commit", "git_dirty", "git_dirty_code", "versions", "lock", "host",
                   "platform", "cpu", "cpu_count")


class RunStatus(StrEnum):
    RUNNING = "running"  # written at the start of each invocation
    COMPLETE = "complete"  # every task's shard is committed


@dataclass
class RunSegment:
    """One invocation of ``bench run`` on the folder."""

    start_time: str  # ISO 8601, UTC
    backend: str
    workers: int
    tasks_todo: int  # tasks this invocation found left to run
    git_commit: str | None = None  # the code this invocation ran
    end_time: str | None = None
    wall_s: float | None = None  # s


@dataclass
class SeedRule:
    """How episode indices map to env seeds (:func:`bench.harness.suite.episode_seed`)."""

    base: int
    rule: str
    first: int
    last: int


@dataclass
class MergedFrom:
    """A run folder whose rows a merged report (``bench report --with``) holds."""

    dir: str
    suite_hash: str
    git_commit: str | None


@dataclass
class RunManifest:
    suite: Suite  # read back through parse_suite (without loading plugins)
    suite_hash: str
    suite_source: str
    seeds: SeedRule
    tasks: int
    episodes: int
    provenance: dict[str, Any]  # PROVENANCE_KEYS: code and machine, as provenance() gives
    # cell -> what it loaded (e.g. weight hashes); None: a record from before it was kept
    controller_provenance: dict[str, Any] | None
    privileged_controllers: list[str]  # cells handed the ground-truth perception
    backend: str
    workers: int
    argv: list[str]
    start_time: str  # of the first invocation
    runs: list[RunSegment]
    end_time: str | None = None
    status: RunStatus = RunStatus.RUNNING
    errors: int | None = None  # episodes that ended in an error row, once complete
    ray: dict[str, Any] | None = None  # the cluster a Ray run used (free-form)
    merged_from: list[MergedFrom] | None = None  # a merged report's sources, first its own
    # cells whose rows episodes.csv kept without shards (bench.harness.store.kept_cells)
    kept_cells: list[str] | None = None
    schema_version: int = SCHEMA_VERSION

    @property
    def git_commit(self) -> str | None:
        return self.provenance.get("git_commit")

    @property
    def git_dirty(self) -> bool | None:
        return self.provenance.get("git_dirty")

    @property
    def git_dirty_code(self) -> list[str] | None:
        """Uncommitted code files when the run started (None: not recorded or no git)."""
        return self.provenance.get("git_dirty_code")

    def to_json(self) -> dict[str, Any]:
        """The JSON form: the provenance keys at the top level, as the file has them."""
        d = asdict(self)
        d.pop("provenance")
        d["suite"] = self.suite.to_dict()
        d["status"] = self.status.value
        for key in ("ray", "merged_from", "kept_cells"):
            if d[key] is None:
                d.pop(key)
        out = {k: d.pop(k) for k in ("suite", "suite_hash", "suite_source", "seeds", "tasks",
                                      "episodes")}
        return {**out, **self.provenance, **d}

    @classmethod
    def from_json(cls, data: Any, source: str = "manifest") -> RunManifest:
        """A manifest read back; a damaged one is a one-line :class:`BenchError`."""
        if not isinstance(data, dict):
            raise BenchError(f"{source} is damaged: not a JSON object")
        record_version(data, SCHEMA_VERSION, source)
        try:
            suite = parse_suite(json.loads(json.dumps(data["suite"])), source=source,
                                plugins=False)
            return cls(
                suite=suite, suite_hash=str(data["suite_hash"]),
                suite_source=str(data.get("suite_source", "")),
                seeds=SeedRule(**data["seeds"]), tasks=int(data["tasks"]),
                episodes=int(data["episodes"]),
                provenance={k: data.get(k) for k in PROVENANCE_KEYS},
                controller_provenance=None if data.get("controller_provenance") is None
                else dict(data["controller_provenance"]),
                privileged_controllers=list(data.get("privileged_controllers") or []),
                backend=str(data["backend"]), workers=int(data["workers"]),
                argv=list(data.get("argv") or []), start_time=str(data["start_time"]),
                runs=[RunSegment(**r) for r in data.get("runs") or []],
                end_time=data.get("end_time"), status=RunStatus(data.get("status", "running")),
                errors=data.get("errors"), ray=data.get("ray"),
                merged_from=None if data.get("merged_from") is None
                else [MergedFrom(**m) for m in data["merged_from"]],
                kept_cells=None if data.get("kept_cells") is None
                else [str(c) for c in data["kept_cells"]],
                schema_version=SCHEMA_VERSION)
        except BenchError as e:
            raise BenchError(f"{source}: its suite cannot be read: {e}") from e
        except (KeyError, TypeError, ValueError) as e:
            raise BenchError(f"{source} is damaged: {type(e).__name__}: {e}") from e

    @classmethod
    def load(cls, path: Path) -> RunManifest:
        return cls.from_json(read_json(path), str(path))
