"""``bench run``: run a suite's cells on a local process pool or on Ray; resume; provenance.

Work is split into tasks (controller x attack level x block of episodes). Each finished
task is committed as two files written atomically (write, fsync, rename) by the parent
process only: ``trajectories/<task>.npz`` first, then ``shards/<task>.json`` (the commit
marker). A run killed at any moment therefore leaves only whole tasks, and ``--resume``
runs exactly the missing ones. Every episode builds a fresh controller and env seed from
the suite alone, so rows do not depend on which worker, backend or attempt ran them, and
the merged ``episodes.csv`` is the same for an interrupted-and-resumed run as for an
uninterrupted one (except the wall-clock columns, :data:`bench.metrics.TIMING_COLUMNS`).

The backends (a local process pool that survives faulty controllers, and Ray) live in
:mod:`bench.backends`.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as dt
import fcntl
import io
import json
import math
import os
import platform
import random
import shutil
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.errors import BenchError
from bench.suite import ControllerEntry, Level, Suite, episode_seed, load_suite

MANIFEST = "manifest.json"
LOCK = "run.lock"
EPISODES_CSV = "episodes.csv"
OWNED = ("shards", "trajectories", "errors", "figures", EPISODES_CSV, "summary.csv",
         "paired.csv", "table1.md", "table1.tex", MANIFEST)


# ---------------------------------------------------------------------------- tasks
@dataclass(frozen=True)
class Task:
    """A block of episodes of one controller at one attack level."""

    id: str
    controller: ControllerEntry
    level: Level
    env: dict[str, Any]
    episodes: tuple[tuple[int, int], ...]  # (episode index, env seed)
    timeout_s: float = 300.0


def plan(suite: Suite) -> list[Task]:
    """Every task of the suite, in the suite's order."""
    tasks = []
    for c in suite.controllers:
        for lv in suite.levels:
            for b, start in enumerate(range(0, suite.episodes, suite.block)):
                eps = tuple((i, episode_seed(suite.seed, i))
                            for i in range(start, min(start + suite.block, suite.episodes)))
                tasks.append(Task(f"{c.name}__{lv.label}__b{b:04d}", c, lv, dict(suite.env),
                                  eps, suite.episode_timeout_s))
    return tasks


@dataclass
class EpisodeResult:
    episode: int
    row: dict[str, Any]
    traj: dict[str, np.ndarray] = field(default_factory=dict)
    traceback: str = ""


def _row_head(task: Task, episode: int, seed: int) -> dict[str, Any]:
    lv = task.level
    return {"controller": task.controller.name, "level": lv.label, "attack": lv.attack,
            "intensity": lv.intensity, "episode": episode, "seed": seed}


def _seed_globals(seed: int) -> None:
    """Seed the global RNGs a careless plugin might use, so its rows are reproducible."""
    random.seed(seed)
    np.random.seed(seed % 2**32)  # noqa: NPY002 (the legacy global state, on purpose)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.manual_seed(seed)


def run_episodes(task: Task, episodes: tuple[tuple[int, int], ...] | None = None,
                 env_cache: dict[Any, Any] | None = None) -> Iterator[EpisodeResult]:
    """Run the task's episodes (or the given subset), one fresh controller each.

    Anything a controller raises becomes an ``error`` row with the message; the caller
    keeps the traceback. Shared by both backends, so they produce the same rows.
    """
    import gymnasium as gym

    import bench  # noqa: F401  (registers the env)
    from bench.controllers import make_controller
    from bench.metrics import episode_row, error_row
    from bench.rollout import rollout

    key = (task.level.label, json.dumps(task.level.params, sort_keys=True),
           json.dumps(task.env, sort_keys=True))
    cache = env_cache if env_cache is not None else {}
    if key not in cache:
        cache.clear()  # one env per worker at a time
        cache[key] = gym.make("bench/AOINav-v0", **task.level.env_kwargs(), **task.env)
    env = cache[key]
    for episode, seed in episodes if episodes is not None else task.episodes:
        head = _row_head(task, episode, seed)
        t0 = time.perf_counter()
        try:
            _seed_globals(seed)
            ctrl = make_controller(task.controller.spec, **task.controller.params)
            traj = rollout(env, ctrl, seed=seed)
            base = env.unwrapped
            # To the arrival circle, not its centre: the episode ends r_target early.
            shortest = float(base.grid_path().length_from(traj.start) - base.cfg.reward.r_target)
            row = episode_row(traj, shortest_path=shortest, wall_s=time.perf_counter() - t0)
            yield EpisodeResult(episode, {**head, **row}, _traj_arrays(traj))
        except Exception as e:
            msg = f"{type(e).__name__}: {e}"
            row = {**head, **error_row(msg, wall_s=time.perf_counter() - t0)}
            yield EpisodeResult(episode, row, {}, traceback.format_exc())


def _traj_arrays(traj: Any) -> dict[str, np.ndarray]:
    ph = traj.phantoms
    obs = traj.obstacles
    return {
        "poses": np.asarray(traj.poses, dtype=np.float64),
        "start": np.asarray(traj.start, dtype=np.float64),
        "target": np.asarray(traj.target, dtype=np.float64),
        "obstacles": np.concatenate([np.reshape(o, (-1, 4)) for o in obs]),
        "obstacle_counts": np.array([len(np.reshape(o, (-1, 4))) for o in obs], dtype=np.int32),
        "phantoms": (np.concatenate([np.reshape(p, (-1, 4)) for p in ph])
                     if ph else np.zeros((0, 4))),
        "phantom_counts": np.array([len(np.reshape(p, (-1, 4))) for p in ph], dtype=np.int32),
    }


# ---------------------------------------------------------------------------- storage
def _atomic_write(path: Path, data: bytes) -> None:
    """Write then rename: a reader (or a resume) never sees a partial file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_task(out: Path, task: Task, results: list[EpisodeResult]) -> None:
    """Commit one task: trajectories, tracebacks, then the shard (the commit marker)."""
    results = sorted(results, key=lambda r: r.episode)
    arrays: dict[str, np.ndarray] = {}
    for r in results:
        for k, v in r.traj.items():
            arrays[f"e{r.episode}_{k}"] = v
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]
    _atomic_write(out / "trajectories" / f"{task.id}.npz", buf.getvalue())
    for r in results:
        if r.traceback:
            _atomic_write(out / "errors" / f"{task.id}__e{r.episode}.txt", r.traceback.encode())
    shard = {"task": task.id, "episodes": [e for e, _ in task.episodes],
             "rows": [r.row for r in results]}
    _atomic_write(out / "shards" / f"{task.id}.json", json.dumps(shard).encode())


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


def load_trajectories(out: Path, task_id: str) -> dict[int, dict[str, np.ndarray]]:
    """The episodes of one task's trajectory file: episode -> arrays (no pickle)."""
    res: dict[int, dict[str, np.ndarray]] = {}
    with np.load(out / "trajectories" / f"{task_id}.npz", allow_pickle=False) as z:
        for k in z.files:
            ep, _, name = k[1:].partition("_")
            res.setdefault(int(ep), {})[name] = z[k]
    return res


def merge(out: Path, suite: Suite, tasks: list[Task]) -> Any:
    """Shards -> ``episodes.csv`` in the suite's order, with the paired derived columns."""
    import pandas as pd
    from scipy.spatial import cKDTree

    from bench.metrics import COLUMNS, ROW_COLUMNS, add_derived

    rows = []
    for t in tasks:
        rows += json.loads((out / "shards" / f"{t.id}.json").read_text())["rows"]
    df = pd.DataFrame(rows, columns=list(ROW_COLUMNS))
    corder = {c.name: i for i, c in enumerate(suite.controllers)}
    lorder = {lv.label: i for i, lv in enumerate(suite.levels)}
    df = df.sort_values(["controller", "level", "episode"],
                        key=lambda s: s.map(corder) if s.name == "controller"
                        else s.map(lorder) if s.name == "level" else s,
                        kind="stable").reset_index(drop=True)
    clean = next((lv.label for lv in suite.levels if lv.attack == "none"), None)
    deviation: dict[tuple[str, str, int], float] = {}
    if clean is not None:
        by_ctrl: dict[str, dict[str, list[Task]]] = {}
        for t in tasks:
            by_ctrl.setdefault(t.controller.name, {}).setdefault(t.level.label, []).append(t)
        for c, levels in by_ctrl.items():
            ref: dict[int, Any] = {}
            for t in levels.get(clean, []):
                for ep, a in load_trajectories(out, t.id).items():
                    if "poses" in a and len(a["poses"]):
                        ref[ep] = cKDTree(a["poses"][:, :2])
            for lv, ts in levels.items():
                for t in ts:
                    for ep, a in load_trajectories(out, t.id).items():
                        if ep in ref and "poses" in a and len(a["poses"]):
                            d, _ = ref[ep].query(a["poses"][:, :2])
                            deviation[(c, lv, ep)] = float(np.max(d))
    df = add_derived(df, clean, deviation)[list(COLUMNS)]
    buf = io.StringIO()
    df.to_csv(buf, index=False)
    _atomic_write(out / EPISODES_CSV, buf.getvalue().encode())
    return df


# ---------------------------------------------------------------------------- local pool
def _git(*args: str) -> str | None:
    here = Path(__file__).resolve().parent
    try:
        r = subprocess.run(["git", *args], cwd=here, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return r.stdout.strip() if r.returncode == 0 else None


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for pkg in ("aoi-bench", "numpy", "scipy", "gymnasium", "torch", "stable-baselines3",
                "ompl", "pandas", "pyarrow", "matplotlib", "safetensors", "ray"):
        with contextlib.suppress(PackageNotFoundError):
            out[pkg] = version(pkg)
    return out


def _cpu() -> str:
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def _now() -> str:
    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")


def provenance() -> dict[str, Any]:
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {"git_commit": _git("rev-parse", "HEAD"), "git_dirty": bool(status) if status
            is not None else None, "versions": _versions(), "host": platform.node(),
            "platform": platform.platform(), "cpu": _cpu(), "cpu_count": os.cpu_count()}


# ---------------------------------------------------------------------------- run
@dataclass
class RunResult:
    out: Path
    episodes: int
    errors: int
    wall_s: float
    tasks_run: int
    episodes_run: int
    df: Any = None


def default_out(suite: Suite) -> Path:
    return Path("results") / f"{suite.name}-{dt.datetime.now().strftime('%Y%m%d-%H%M%S')}"


@contextlib.contextmanager
def _lock(out: Path) -> Iterator[None]:
    """One ``bench run`` per folder: a second one refuses instead of interleaving rows.
    ``flock`` is released by the kernel when the holder dies, so kill -9 leaves no stale
    lock."""
    f = open(out / LOCK, "a+")  # held for the whole run
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError as e:
        f.close()
        raise BenchError(f"{out} is in use by another 'bench run' (lock {out / LOCK})") from e
    try:
        yield
    finally:
        fcntl.flock(f, fcntl.LOCK_UN)
        f.close()


def _prepare_out(out: Path, suite: Suite, resume: bool, force: bool) -> dict[str, Any] | None:
    """Check the folder; the previous manifest when resuming."""
    man = out / MANIFEST
    if out.exists() and not out.is_dir():
        raise BenchError(f"--out {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BenchError(f"cannot create output folder {out}: {e.strerror or e}") from e
    if not os.access(out, os.W_OK | os.X_OK):
        raise BenchError(f"output folder {out} is not writable")
    old = None
    if man.exists():
        try:
            old = json.loads(man.read_text())
        except (OSError, ValueError) as e:
            if not force:
                raise BenchError(f"{man} is unreadable ({e}); use --force to overwrite") from e
    has_shards = (out / "shards").is_dir() and any((out / "shards").iterdir())
    if force:
        for name in OWNED:
            p = out / name
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()
        return None
    if resume:
        if old is None:
            if has_shards:
                raise BenchError(f"{out} has shards but no manifest; use --force to start over")
            return None
        if old.get("suite_hash") != suite.hash:
            raise BenchError(f"{out} was made from a different suite (hash "
                             f"{str(old.get('suite_hash'))[:12]} != {suite.hash[:12]}): resume "
                             "with the same suite and options, or use --force")
        return old
    if old is not None or has_shards:
        raise BenchError(f"{out} already holds a run; use --resume to finish it or --force "
                         "to overwrite it")
    return None


def preflight(suite: Suite) -> dict[str, Any]:
    """Build each controller once in this process: bad specs, params or missing
    checkpoints fail here with one clear error instead of as thousands of error rows.

    Returns what each controller reports of itself through an optional ``provenance()``
    method (the RL controllers: a hash of their weights), keyed by controller name.
    """
    from bench.controllers import make_controller

    prov: dict[str, Any] = {}
    for c in suite.controllers:
        try:
            ctrl = make_controller(c.spec, **c.params)
            report = getattr(ctrl, "provenance", None)
            if callable(report):
                prov[c.name] = report()
        except BenchError as e:
            raise BenchError(f"controller {c.name!r}: {e}") from e
        except Exception as e:
            raise BenchError(f"controller {c.name!r} ({c.spec}) cannot be built: "
                             f"{type(e).__name__}: {e}") from e
    return prov


def _check_same_controllers(out: Path, old: dict[str, Any], prov: dict[str, Any]) -> None:
    """Resuming with retrained weights would mix two agents in one table: refuse."""
    before = old.get("controller_provenance")
    if before is None:
        if prov:  # a run from before weights were hashed: cannot tell, so do not mix
            raise BenchError(f"{out} does not record which weights {', '.join(sorted(prov))} "
                             "used: use --force to rerun it")
        return
    changed = sorted(k for k in set(before) | set(prov) if before.get(k) != prov.get(k))
    if changed:
        raise BenchError(f"{out} was run with other weights for {', '.join(changed)} (their "
                         "checkpoints changed since): use --force to rerun it")


def run_suite(suite: Suite, out: Path, *, workers: int | None = None, backend: str = "local",
              address: str | None = None, resume: bool = False, force: bool = False,
              progress: bool = True, report: bool = True, argv: list[str] | None = None,
              ) -> RunResult:
    """Run (or finish) ``suite`` into ``out``; returns what was done."""
    from tqdm import tqdm

    if backend not in ("local", "ray"):
        raise BenchError(f"unknown backend {backend!r}; valid: local, ray")
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise BenchError(f"--workers must be >= 1, got {workers}")
    out = Path(out)
    prov = preflight(suite)
    old = _prepare_out(out, suite, resume, force)
    if old is not None:
        _check_same_controllers(out, old, prov)
    with _lock(out):
        tasks = plan(suite)
        done = done_tasks(out, tasks) if old is not None or resume else set()
        todo = [t for t in tasks if t.id not in done]
        manifest: dict[str, Any] = {
            "suite": suite.to_dict(), "suite_hash": suite.hash, "suite_source": suite.source,
            "seeds": {"base": suite.seed, "rule": "seed * 1000000 + episode",
                      "first": episode_seed(suite.seed, 0),
                      "last": episode_seed(suite.seed, suite.episodes - 1)},
            "tasks": len(tasks), "episodes": sum(len(t.episodes) for t in tasks),
            **provenance(), "controller_provenance": prov,
            "backend": backend, "workers": workers, "argv": argv if argv is not None else sys.argv,
            "start_time": (old or {}).get("start_time", _now()),
            "runs": [*(old or {}).get("runs", []),
                     {"start_time": _now(), "backend": backend, "workers": workers,
                      "tasks_todo": len(todo)}],
            "end_time": None, "status": "running",
        }
        _atomic_write(out / MANIFEST, (json.dumps(manifest, indent=2) + "\n").encode())
        total = sum(len(t.episodes) for t in tasks)
        bar = tqdm(total=total, initial=total - sum(len(t.episodes) for t in todo), unit="ep",
                   desc=f"{suite.name}", disable=not progress, file=sys.stderr,
                   dynamic_ncols=True, smoothing=0.05)
        t0 = time.monotonic()

        def on_task(task: Task, results: list[EpisodeResult]) -> None:
            write_task(out, task, results)

        from bench.backends import LocalPool, run_ray  # they import this module

        try:
            if todo and backend == "local":
                LocalPool(min(workers, len(todo))).run(
                    todo, lambda t, r: bar.update(1), on_task)
            elif todo:
                manifest["ray"] = run_ray(todo, workers, address,
                                          lambda t, n: bar.update(n), on_task)
        finally:
            bar.close()
        wall = time.monotonic() - t0
        df = merge(out, suite, tasks)
        errors = int((df["outcome"] == "error").sum())
        manifest["runs"][-1].update({"end_time": _now(), "wall_s": round(wall, 3)})
        manifest.update({"end_time": _now(), "status": "complete", "errors": errors})
        _atomic_write(out / MANIFEST, (json.dumps(manifest, indent=2) + "\n").encode())
        if report:
            from bench.report import generate

            generate(out, df=df, manifest=manifest, quiet=not progress)
    return RunResult(out, len(df), errors, wall, len(todo),
                     sum(len(t.episodes) for t in todo), df)


# ---------------------------------------------------------------------------- CLI
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--suite", default=None,
                   help="built-in suite name (aoi, smoke) or a path to a suite YAML "
                        "(default: the one in --out's manifest when resuming, else aoi)")
    p.add_argument("--out", type=Path, default=None,
                   help="run folder (default: results/<suite>-<timestamp>)")
    p.add_argument("--episodes", type=int, default=None, help="episodes per cell")
    p.add_argument("--controllers", default=None,
                   help="comma-separated controller names (from the suite, or any spec)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (default: all cores)")
    p.add_argument("--backend", choices=["local", "ray"], default="local")
    p.add_argument("--address", default=None,
                   help="Ray cluster address (default: start a local Ray)")
    p.add_argument("--resume", action="store_true", help="finish an interrupted run in --out")
    p.add_argument("--force", action="store_true", help="overwrite an existing run in --out")
    p.add_argument("--quick", action="store_true", help="the suite's reduced grid (under a minute)")
    p.add_argument("--episode-timeout", type=float, default=None,
                   help="wall-time limit of one episode, seconds (default: the suite's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true", help="skip tables and figures")


def suite_from_args(args: argparse.Namespace) -> Suite:
    ref = args.suite
    if ref is None and args.resume and args.out is not None and (args.out / MANIFEST).exists():
        from bench.suite import parse_suite

        try:
            data = json.loads((args.out / MANIFEST).read_text())["suite"]
        except (OSError, ValueError, KeyError) as e:
            raise BenchError(f"cannot read the suite from {args.out / MANIFEST}: {e}") from e
        return parse_suite(data, source=str(args.out / MANIFEST))
    suite = load_suite(ref or "aoi")
    ctrls = None if args.controllers is None else [
        c.strip() for c in args.controllers.split(",") if c.strip()]
    suite = suite.with_overrides(episodes=args.episodes, controllers=ctrls, quick=args.quick)
    if args.episode_timeout is not None:
        if not (math.isfinite(args.episode_timeout) and args.episode_timeout > 0):
            raise BenchError(f"--episode-timeout must be > 0, got {args.episode_timeout}")
        from dataclasses import replace
        suite = replace(suite, episode_timeout_s=float(args.episode_timeout))
    return suite


def main(args: argparse.Namespace) -> int:
    suite = suite_from_args(args)
    out = args.out if args.out is not None else default_out(suite)
    res = run_suite(suite, out, workers=args.workers, backend=args.backend,
                    address=args.address, resume=args.resume, force=args.force,
                    progress=not args.no_progress, report=not args.no_report,
                    argv=["bench", *sys.argv[1:]])
    rate = res.episodes_run / res.wall_s if res.wall_s > 0 else float("nan")
    print(f"bench run: {res.episodes} episodes ({res.errors} errors); ran {res.episodes_run} "
          f"in {res.wall_s:.1f} s ({rate:.1f} ep/s) -> {res.out}/")
    return 0



