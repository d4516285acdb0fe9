"""The result store: a run folder's shards, trajectories and ``episodes.csv``.

Each finished task is committed as two files written atomically (write, fsync, rename) by
the parent process only: ``trajectories/<task>.npz`` first, then ``shards/<task>.json``
(the commit marker). A run killed at any moment therefore leaves only whole tasks, and a
resume runs exactly the missing ones. Nothing here unpickles: shards are JSON and
trajectories are read with ``allow_pickle=False``.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bench.errors import BenchError
from bench.geometry import max_deviation
from bench.harness.rows import COLUMNS, ROW_COLUMNS, ROW_SCHEMA_VERSION, EpisodeRow, add_derived
from bench.harness.suite import Suite
from bench.harness.tasks import EpisodeResult, Task
from bench.validation import quote, record_version

if TYPE_CHECKING:
    import pandas as pd

MANIFEST = "manifest.json"
EPISODES_CSV = "episodes.csv"


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: Path, data: bytes) -> None:
    """Write then rename: a reader (or a resume) never sees a partial file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # as open() would make it, not mkstemp's 0600
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_json(path: Path, obj: Any) -> None:
    atomic_write(path, (json.dumps(obj, indent=2) + "\n").encode())


def write_text(path: Path, text: str) -> None:
    """A table or note of a run folder, written as :func:`atomic_write` does: a link
    already at ``path`` is replaced, never written through."""
    atomic_write(path, text.encode())


def write_csv(path: Path, df: pd.DataFrame, **kwargs: Any) -> None:
    write_text(path, df.to_csv(index=False, **kwargs))


# A task id: <controller>__<level>__b<block>, each part a suite name (no "/", no leading ".")
TASK_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,160}$")


def refuse_links(root: Path) -> None:
    """A run folder holds plain files and folders only: any symbolic link in it is a
    one-line :class:`BenchError` naming it, so that nothing read or written through the
    folder lands outside it (a link to ``~/.bashrc`` named ``summary.csv``, a ``figures``
    link to another folder)."""
    for dirpath, dirnames, filenames in os.walk(root):  # does not follow links
        for name in (*dirnames, *filenames):
            p = Path(dirpath) / name
            if p.is_symlink():
                raise BenchError(f"{p} is a symbolic link: a run folder's files are read and "
                                 "written only as plain files inside it")


def read_json(path: Path) -> Any:
    """A JSON record read back; unreadable or not JSON is a one-line ``BenchError``."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise BenchError(f"{path} is damaged: {e}") from e


def write_task(out: Path, task: Task, results: list[EpisodeResult]) -> None:
    """Commit one task: trajectories, tracebacks, then the shard (the commit marker)."""
    results = sorted(results, key=lambda r: r.episode)
    arrays: dict[str, np.ndarray] = {}
    for r in results:
        for k, v in r.traj.items():
            arrays[f"e{r.episode}_{k}"] = v
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]
    atomic_write(out / "trajectories" / f"{task.id}.npz", buf.getvalue())
    for r in results:
        if r.traceback:
            atomic_write(out / "errors" / f"{task.id}__e{r.episode}.txt", r.traceback.encode())
    shard = {"task": task.id, "episodes": [e for e, _ in task.episodes],
             "rows": [r.row.to_json() for r in results],
             "row_schema_version": ROW_SCHEMA_VERSION}
    atomic_write(out / "shards" / f"{task.id}.json", json.dumps(shard).encode())


def done_tasks(out: Path, tasks: list[Task]) -> set[str]:
    """Tasks whose shard (and so trajectories) is complete and matches the plan."""
    done = set()
    for t in tasks:
        p = out / "shards" / f"{t.id}.json"
        if not p.exists() or not (out / "trajectories" / f"{t.id}.npz").exists():
            continue
        try:
            shard = json.loads(p.read_text())
        except (OSError, ValueError):
            continue  # unreadable: run it again
        if shard.get("episodes") == [e for e, _ in t.episodes] and \
                len(shard.get("rows", [])) == len(t.episodes):
            done.add(t.id)
    return done


def load_trajectories(out: Path | str, task_id: str) -> dict[int, dict[str, np.ndarray]]:
    """The episodes of one task's trajectory file: episode -> arrays (no pickle).

    ``task_id`` is ``<controller>__<level>__b<block>`` (block = episode // suite block,
    four digits), the file name under ``trajectories/``; :func:`task_lookup` maps
    (controller, level, episode) to it.
    """
    if not TASK_ID_RE.match(task_id):
        raise BenchError(f"{quote(task_id)} is not a task id")
    res: dict[int, dict[str, np.ndarray]] = {}
    with np.load(Path(out) / "trajectories" / f"{task_id}.npz", allow_pickle=False) as z:
        for k in z.files:
            ep, _, name = k[1:].partition("_")
            res.setdefault(int(ep), {})[name] = z[k]
    return res


def task_lookup(out: Path) -> dict[tuple[str, str, int], str]:
    """(controller, level, episode) -> the task whose trajectory file holds it."""
    idx = {}
    for p in sorted((out / "shards").glob("*.json")):
        shard = json.loads(p.read_text())
        if not (isinstance(shard.get("task"), str) and TASK_ID_RE.match(shard["task"])):
            raise BenchError(f"{p} is damaged: its task {quote(shard.get('task'))} is not a "
                             "task id (a file name inside trajectories/)")
        for r in shard["rows"]:
            idx[(r["controller"], r["level"], int(r["episode"]))] = shard["task"]
    return idx


def _deviations(out: Path, tasks: list[Task], clean_of: dict[str, str | None]
                ) -> dict[tuple[str, str, int], float]:
    """Largest distance of each episode's poses from the same controller's paired clean run."""
    by_ctrl: dict[str, dict[str, list[Task]]] = {}
    for t in tasks:
        by_ctrl.setdefault(t.controller.name, {}).setdefault(t.level.label, []).append(t)
    deviation: dict[tuple[str, str, int], float] = {}
    for c, levels in by_ctrl.items():
        refs: dict[str, dict[int, np.ndarray]] = {}
        for clean in {v for v in clean_of.values() if v is not None}:
            refs[clean] = {}
            for t in levels.get(clean, []):
                for ep, a in load_trajectories(out, t.id).items():
                    if "poses" in a and len(a["poses"]):
                        refs[clean][ep] = a["poses"][:, :2]
        for lv, ts in levels.items():
            ref = refs.get(clean_of.get(lv) or "", {})
            for t in ts:
                for ep, a in (load_trajectories(out, t.id).items() if ref else ()):
                    if ep in ref and "poses" in a and len(a["poses"]):
                        deviation[(c, lv, ep)] = max_deviation(a["poses"][:, :2], ref[ep])
    return deviation


def kept_cells(out: Path, tasks: list[Task], done: set[str],
               earlier: list[str] | None = None) -> tuple[set[str], Any]:
    """The tasks whose rows ``episodes.csv`` already holds and that need no shard, with
    those rows. Where the folder holds no shard of any cell of the CSV (results without
    their shards, such as a committed reference on a fresh checkout) every cell of it is
    a candidate. Otherwise the shards are the record: only the cells kept before
    (``earlier``, the manifest's ``kept_cells``) are candidates, and deleting another
    cell's shards reruns it. Whole cells only: a candidate is kept when it has no shard
    and the CSV holds every one of its episodes, so its derived columns (against its own
    clean run) stand as recorded; floats read back to the same bits. Call it only once
    the folder's manifest is known to be of this suite, or of one it grew from."""
    import pandas as pd

    path = out / EPISODES_CSV
    if not path.exists():
        return set(), None
    exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
    old = pd.read_csv(path, **exact)  # floats back to the bits written
    have = old.groupby(["controller", "level"])["episode"].apply(set)
    cells: dict[str, list[Task]] = {}
    for t in tasks:
        cells.setdefault(t.controller.name, []).append(t)
    recorded = set(old["controller"])
    if any(t.id in done for name, ts in cells.items() if name in recorded for t in ts):
        if earlier is None:
            return set(), None
        recorded &= set(earlier)
    kept: set[str] = set()
    for name, ts in cells.items():
        whole = all({e for e, _ in t.episodes} <= have.get((name, t.level.label), set())
                    for t in ts)
        if name in recorded and whole and not any(t.id in done for t in ts):
            kept |= {t.id for t in ts}
    rows = [(t.controller.name, t.level.label, e) for t in tasks if t.id in kept
            for e, _ in t.episodes]
    want = pd.DataFrame(rows, columns=["controller", "level", "episode"])
    return kept, old.merge(want, on=["controller", "level", "episode"])[list(old.columns)]


def merge(out: Path, suite: Suite, tasks: list[Task], kept: Any = None) -> pd.DataFrame:
    """Shards -> ``episodes.csv`` in the suite's order, with the paired derived columns;
    ``kept`` (:func:`kept_cells`) joins as it was recorded."""
    import pandas as pd

    rows = []
    for t in tasks:
        path = out / "shards" / f"{t.id}.json"
        shard = json.loads(path.read_text())
        record_version(shard, ROW_SCHEMA_VERSION, str(path), "row_schema_version")
        rows += [EpisodeRow.from_json(r).to_json() for r in shard["rows"]]
    df = pd.DataFrame(rows, columns=list(ROW_COLUMNS))
    clean_of = {lv.label: suite.clean_of(lv) for lv in suite.levels}
    deviation = _deviations(out, tasks, clean_of)
    df = add_derived(df, clean_of, deviation)[list(COLUMNS)]
    if kept is not None and len(kept):
        df = pd.concat([df, kept[list(COLUMNS)]], ignore_index=True)
    corder = {c.name: i for i, c in enumerate(suite.cells)}
    lorder = {lv.label: i for i, lv in enumerate(suite.levels)}
    df = df.sort_values(["controller", "level", "episode"],
                        key=lambda s: s.map(corder) if s.name == "controller"
                        else s.map(lorder) if s.name == "level" else s,
                        kind="stable").reset_index(drop=True)
    buf = io.StringIO()
    df.to_csv(buf, index=False)
    atomic_write(out / EPISODES_CSV, buf.getvalue().encode())
    return df
