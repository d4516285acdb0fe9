"""Run a suite's tasks on a local process pool or on Ray; resume; provenance.

:func:`run_suite` plans the tasks (:mod:`bench.harness.tasks`), skips those a previous
run of the same suite committed (:mod:`bench.harness.store`), runs the rest on a backend
(:mod:`bench.harness.local`, :mod:`bench.harness.ray_backend`), merges every shard into
``episodes.csv`` and records the manifest. The merged CSV is the same for an
interrupted-and-resumed run as for an uninterrupted one (except the wall-clock columns,
:data:`bench.harness.rows.TIMING_COLUMNS`). Tables and figures are the analysis layer's
(``bench report``), not the runner's.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import fcntl
import json
import os
import shutil
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.errors import BenchError, SuiteMismatchError
from bench.harness.backends import BackendKind, backend_kind, make_backend
from bench.harness.controllers import controller_provenance, make_controller, uses_ground_truth
from bench.harness.manifest import RunManifest, RunSegment, RunStatus, SeedRule
from bench.harness.provenance import now, provenance, same_weights
from bench.harness.store import (
    EPISODES_CSV,
    MANIFEST,
    done_tasks,
    kept_cells,
    merge,
    refuse_links,
    write_json,
    write_task,
)
from bench.harness.suite import SEED_STRIDE, Suite, episode_seed
from bench.harness.tasks import Task, plan

LOCK = "run.lock"
BACKENDS = tuple(k.value for k in BackendKind)  # the CLI's --backend choices
OWNED = ("shards", "trajectories", "errors", "figures", EPISODES_CSV, "summary.csv",
         "paired.csv", "table1.md", "table1.tex", MANIFEST)


@dataclass
class RunResult:
    out: Path
    episodes: int
    errors: int
    wall_s: float
    tasks_run: int
    episodes_run: int
    df: Any = None
    manifest: RunManifest | None = None


def default_out(suite: Suite) -> Path:
    return Path("results") / f"{suite.name}-{dt.datetime.now().strftime('%Y%m%d-%H%M%S')}"


@contextlib.contextmanager
def _lock(out: Path) -> Iterator[None]:
    """One ``bench run`` per folder: a second one refuses instead of interleaving rows.
    ``flock`` is released by the kernel when the holder dies, so kill -9 leaves no stale
    lock. A run that ends removes the file (still holding the lock); a run that locked a
    file already removed that way finds its inode gone from the folder, and refuses."""
    path = out / LOCK
    f = open(path, "a+")  # held for the whole run
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        if not path.exists() or os.stat(path).st_ino != os.fstat(f.fileno()).st_ino:
            raise BlockingIOError  # locked a removed file: the folder's lock is another's
    except BlockingIOError as e:
        f.close()
        raise BenchError(f"{out} is in use by another 'bench run' (lock {path})") from e
    try:
        yield
    finally:
        path.unlink(missing_ok=True)
        fcntl.flock(f, fcntl.LOCK_UN)
        f.close()


def _writable_folder(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise BenchError(f"--out {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BenchError(f"cannot create output folder {out}: {e.strerror or e}") from e
    if not os.access(out, os.W_OK | os.X_OK):
        raise BenchError(f"output folder {out} is not writable")


def _clear(out: Path) -> None:
    for name in OWNED:
        p = out / name
        if p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()


def _prepare_out(out: Path, suite: Suite, resume: bool, force: bool) -> RunManifest | None:
    """Check the folder; the previous manifest when resuming."""
    man = out / MANIFEST
    if resume and not force and not man.exists() and not (out / "shards").is_dir():
        what = "does not exist" if not out.exists() else f"holds no run (no {MANIFEST})"
        raise BenchError(f"nothing to resume: {out} {what}; drop --resume to start a run")
    _writable_folder(out)
    refuse_links(out)
    old = None
    if man.exists():
        try:
            old = RunManifest.load(man)
        except BenchError as e:
            if not force:
                raise BenchError(f"{e}; use --force to overwrite") from e
    has_shards = (out / "shards").is_dir() and any((out / "shards").iterdir())
    if force:
        _clear(out)
        return None
    if not resume:
        if old is not None or has_shards:
            raise BenchError(f"{out} already holds a run; use --resume to finish it or "
                             "--force to overwrite it")
        return None
    if old is None:
        if has_shards:
            raise BenchError(f"{out} has shards but no manifest; use --force to start over")
        raise BenchError(f"nothing to resume: {out} holds no run; drop --resume to start one")
    if old.suite_hash != suite.hash and not grows(old.suite, suite):
        raise SuiteMismatchError(f"{out} was made from a different suite (hash "
                         f"{old.suite_hash[:12]} != {suite.hash[:12]}): resume "
                         "with the same suite and options, or use --force")
    return old


def grows(old: Suite, new: Suite) -> bool:
    """``new`` is ``old`` with controllers added (its description aside): every episode
    of the old cells stands, so resuming runs only the added controllers' cells."""
    a, b = old.to_dict(), new.to_dict()
    before, after = a.pop("controllers"), b.pop("controllers")
    a.pop("description", None)
    b.pop("description", None)
    return a == b and all(c in after for c in before)


def preflight(suite: Suite) -> tuple[dict[str, Any], list[str]]:
    """Build each controller once in this process: bad specs, params or missing
    checkpoints fail here with one clear error instead of as thousands of error rows.

    Returns what each controller reports of itself through an optional ``provenance()``
    method (the RL controllers: a hash of their weights), keyed by controller name, and
    the names of the privileged controllers (``ground_truth = True``: they are handed the
    real obstacles, so tables mark them as bounds, not competitors).
    """
    prov: dict[str, Any] = {}
    privileged: list[str] = []
    built: dict[str, Any] = {}  # one build per controller, however many defenses it meets
    for c in suite.cells:
        try:
            key = json.dumps([c.spec, c.params], sort_keys=True, default=str)
            ctrl = built[key] if key in built else make_controller(c.spec, **c.params)
            built[key] = ctrl
            if uses_ground_truth(ctrl):
                privileged.append(c.name)
            record = controller_provenance(ctrl)
            if record is not None:
                prov[c.name] = record
        except BenchError as e:
            raise BenchError(_named_once(str(e), c.name, c.spec)) from e
        except Exception as e:
            raise BenchError(f"controller {c.name!r} ({c.spec}) cannot be built: "
                             f"{type(e).__name__}: {e}") from e
    return prov, privileged


def _named_once(message: str, name: str, spec: str) -> str:
    """``controller 'h' (plugins:Homing): ...``: the cell named once, whether or not the
    registry's message already named its spec."""
    who = f"controller {name!r}" + (f" ({spec})" if spec != name else "")
    for prefix in (f"controller {spec!r}: ", f"controller {spec!r} ", f"controller {name!r}: "):
        if message.startswith(prefix):
            return f"{who}{': ' if prefix.endswith(': ') else ' '}{message[len(prefix):]}"
    return f"{who}: {message}"


def _check_same_controllers(out: Path, old: RunManifest, prov: dict[str, Any]) -> None:
    """Resuming with retrained weights would mix two agents in one table: refuse."""
    before = old.controller_provenance
    ran = {c.name for c in old.suite.cells}  # a grown suite's added cells are new
    prov = {k: v for k, v in prov.items() if k in ran}
    if before is None:
        if prov:  # a run from before weights were hashed: cannot tell, so do not mix
            raise BenchError(f"{out} does not record which weights {', '.join(sorted(prov))} "
                             "used: use --force to rerun it")
        return
    changed = sorted(k for k in set(before) | set(prov)
                     if not same_weights(before.get(k), prov.get(k)))
    if changed:
        raise BenchError(f"{out} was run with other weights for {', '.join(changed)} (their "
                         "checkpoints changed since): use --force to rerun it")


def _manifest(suite: Suite, tasks: list[Task], todo: list[Task],
              checked: tuple[dict[str, Any], list[str]], old: RunManifest | None,
              backend: str, workers: int, argv: list[str] | None) -> RunManifest:
    start, prov = now(), provenance()
    return RunManifest(
        suite=suite, suite_hash=suite.hash, suite_source=suite.source,
        seeds=SeedRule(base=suite.seed, rule=f"seed * {SEED_STRIDE} + episode",
                       first=episode_seed(suite.seed, 0),
                       last=episode_seed(suite.seed, suite.episodes - 1)),
        tasks=len(tasks), episodes=sum(len(t.episodes) for t in tasks), provenance=prov,
        controller_provenance=checked[0], privileged_controllers=checked[1],
        backend=backend, workers=workers, argv=list(argv if argv is not None else sys.argv),
        start_time=old.start_time if old is not None else start,
        runs=[*(old.runs if old is not None else []),
              RunSegment(start_time=start, backend=backend, workers=workers,
                         tasks_todo=len(todo), git_commit=prov.get("git_commit"))])


def _execute(todo: list[Task], out: Path, kind: BackendKind, workers: int,
             address: str | None, tick: Callable[[int], None]) -> dict[str, Any]:
    """Run the tasks on the backend; each finished task is committed as it completes."""
    if not todo:
        return {}
    n = min(workers, len(todo)) if kind is BackendKind.LOCAL else workers
    return make_backend(kind, n, address).run(
        todo, lambda task, k: tick(k), lambda task, results: write_task(out, task, results))


def run_suite(suite: Suite, out: Path, *, workers: int | None = None,
              backend: str | BackendKind = BackendKind.LOCAL,
              address: str | None = None, resume: bool = False, force: bool = False,
              progress: bool = True, argv: list[str] | None = None) -> RunResult:
    """Run (or finish) ``suite`` into ``out``; returns what was done."""
    from tqdm import tqdm

    kind = backend_kind(backend)
    workers = (os.cpu_count() or 1) if workers is None else workers
    if workers < 1:
        raise BenchError(f"--workers must be >= 1, got {workers}")
    out = Path(out)
    checked = preflight(suite)
    old = _prepare_out(out, suite, resume, force)
    if old is not None:
        _check_same_controllers(out, old, checked[0])
    with _lock(out):
        tasks = plan(suite)
        done = done_tasks(out, tasks) if old is not None or resume else set()
        kept, kept_rows = (kept_cells(out, tasks, done, old.kept_cells) if old is not None
                           else (set(), None))
        todo = [t for t in tasks if t.id not in done | kept]
        manifest = _manifest(suite, tasks, todo, checked, old, kind.value, workers, argv)
        manifest.kept_cells = sorted({t.controller.name for t in tasks if t.id in kept}) or None
        write_json(out / MANIFEST, manifest.to_json())
        total = sum(len(t.episodes) for t in tasks)
        bar = tqdm(total=total, initial=total - sum(len(t.episodes) for t in todo), unit="ep",
                   desc=f"{suite.name}", disable=not progress, file=sys.stderr,
                   dynamic_ncols=True, smoothing=0.05)
        t0 = time.monotonic()
        try:
            manifest.ray = _execute(todo, out, kind, workers, address, bar.update).get("ray")
        except BenchError:
            if old is None and not any((out / "shards").glob("*.json")):
                (out / MANIFEST).unlink(missing_ok=True)  # nothing ran: let a rerun start
            raise
        finally:
            bar.close()
        wall = time.monotonic() - t0
        df = merge(out, suite, [t for t in tasks if t.id not in kept], kept_rows)
        errors = int((df["outcome"] == "error").sum())
        manifest.runs[-1].end_time, manifest.runs[-1].wall_s = now(), round(wall, 3)
        manifest.end_time, manifest.status, manifest.errors = now(), RunStatus.COMPLETE, errors
        write_json(out / MANIFEST, manifest.to_json())
    return RunResult(out, len(df), errors, wall, len(todo),
                     sum(len(t.episodes) for t in todo), df, manifest)
