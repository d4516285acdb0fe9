"""Execution backends for :mod:`bench.runner`: the local process pool and Ray.

The local pool is our own (not ``concurrent.futures``) so a faulty controller cannot take
the run down: an exception becomes an ``error`` episode, an episode past its wall-time
limit is ended as ``error`` and its worker replaced, and a worker that dies has its
episode retried once on a fresh worker, then recorded as ``error``. Both backends run
the same tasks through :func:`bench.runner.run_episodes`; only the parent writes results.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import sys
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from bench.errors import BenchError
from bench.runner import EpisodeResult, Task, _row_head, run_episodes


def _worker_main(conn: Connection) -> None:
    """A pool worker: run assigned (task, episodes) and stream each result back."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # one core per worker, no oversubscription
    cache: dict[Any, Any] = {}
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        task, episodes = msg
        try:
            for res in run_episodes(task, episodes, cache):
                conn.send(("episode", task.id, res))
            conn.send(("done", task.id, None))
        except (BrokenPipeError, OSError):
            return


@dataclass
class _Worker:
    proc: Any
    conn: Connection
    job: tuple[Task, list[tuple[int, int]]] | None = None
    since: float = 0.0


class LocalPool:
    """``n`` worker processes, each running one (task, remaining episodes) at a time."""

    def __init__(self, n: int) -> None:
        self.ctx = mp.get_context("spawn")  # no inherited threads or open files
        self.n = n
        self.workers: list[_Worker] = []

    def _spawn(self) -> _Worker:
        parent, child = self.ctx.Pipe()
        p = self.ctx.Process(target=_worker_main, args=(child,), daemon=True)
        p.start()
        child.close()
        return _Worker(p, parent)

    def _retire(self, w: _Worker, kill: bool) -> None:
        if kill and w.proc.is_alive():
            w.proc.kill()
        w.proc.join(timeout=5)
        w.conn.close()
        self.workers.remove(w)

    def close(self) -> None:
        for w in list(self.workers):
            with contextlib.suppress(OSError):
                w.conn.send(None)
        deadline = time.monotonic() + 2
        for w in list(self.workers):
            w.proc.join(timeout=max(0.0, deadline - time.monotonic()))
            self._retire(w, kill=True)

    def run(self, tasks: list[Task], on_result: Callable[[Task, EpisodeResult], None],
            on_task: Callable[[Task, list[EpisodeResult]], None]) -> None:
        from bench.metrics import error_row

        queue: deque[tuple[Task, list[tuple[int, int]]]] = deque(
            (t, list(t.episodes)) for t in tasks)
        got: dict[str, list[EpisodeResult]] = {t.id: [] for t in tasks}
        deaths: dict[tuple[str, int], int] = {}
        left = len(tasks)

        def record(task: Task, res: EpisodeResult) -> None:
            nonlocal left
            got[task.id].append(res)
            on_result(task, res)
            if len(got[task.id]) == len(task.episodes):
                on_task(task, got.pop(task.id))
                left -= 1

        def fail_current(w: _Worker, why: str, retry: bool) -> None:
            assert w.job is not None
            task, eps = w.job
            w.job = None
            if not eps:
                return
            ep, seed = eps[0]
            deaths[(task.id, ep)] = deaths.get((task.id, ep), 0) + 1
            if retry and deaths[(task.id, ep)] < 2:
                queue.appendleft((task, eps))
                return
            row = {**_row_head(task, ep, seed), **error_row(why, wall_s=time.monotonic() - w.since)}
            record(task, EpisodeResult(ep, row))
            if eps[1:]:
                queue.appendleft((task, eps[1:]))

        try:
            while left > 0:
                for w in [w for w in self.workers if w.job is None and not w.proc.is_alive()]:
                    self._retire(w, kill=False)  # died between tasks: nothing to redo
                while len(self.workers) < min(self.n, left):
                    self.workers.append(self._spawn())
                for w in self.workers:
                    if w.job is None and queue:
                        w.job = queue.popleft()
                        w.since = time.monotonic()
                        w.conn.send(w.job)
                busy = [w for w in self.workers if w.job is not None]
                now = time.monotonic()
                wait_s = min([w.since + w.job[0].timeout_s - now for w in busy
                              if w.job is not None] + [1.0])
                ready = wait([w.conn for w in busy] + [w.proc.sentinel for w in busy],
                             timeout=max(0.0, wait_s))
                for w in busy:
                    if w.conn in ready or w.proc.sentinel in ready:
                        self._drain(w, record)
                    if w.job is not None and not w.proc.is_alive():
                        self._drain(w, record)
                        code = w.proc.exitcode
                        fail_current(w, f"worker process died (exit code {code}) while "
                                     "running this episode, twice", retry=True)
                        self._retire(w, kill=False)
                    elif w.job is not None and time.monotonic() - w.since > w.job[0].timeout_s:
                        limit = w.job[0].timeout_s
                        self._retire(w, kill=True)
                        fail_current(w, f"timeout: episode exceeded the wall-time limit "
                                     f"of {limit:g} s; worker replaced", retry=False)
        finally:
            self.close()

    def _drain(self, w: _Worker, record: Callable[[Task, EpisodeResult], None]) -> None:
        """Take every message the worker has sent (also those sent just before dying)."""
        while True:
            try:
                if not w.conn.poll():
                    return
                kind, _, res = w.conn.recv()
            except (EOFError, OSError):
                return
            if w.job is None:
                continue
            task, eps = w.job
            if kind == "episode":
                eps.pop(0)
                w.since = time.monotonic()
                record(task, res)
            elif kind == "done":
                w.job = None


# ---------------------------------------------------------------------------- ray
def _ray_task(task: Task, episodes: tuple[tuple[int, int], ...] | None = None
              ) -> list[EpisodeResult]:
    return list(run_episodes(task, episodes))


RAY_GRACE_S = 5.0  # worker start-up allowance on top of the per-episode limits


def run_ray(tasks: list[Task], workers: int, address: str | None,
            on_result: Callable[[Task, int], None],
            on_task: Callable[[Task, list[EpisodeResult]], None]) -> dict[str, Any]:
    """The same tasks as Ray remote tasks; the driver commits the shards.

    Faults, as in the local pool: a block whose worker died (Ray retries it once) or that
    ran past its episodes' wall-time limits is cancelled and split into one Ray task per
    episode, so only the guilty episode becomes an ``error`` row. At most as many tasks
    as CPUs are in flight, so a task's deadline counts from about when it starts.
    """
    try:
        import ray
    except ImportError as e:
        raise BenchError("the Ray backend needs Ray: pip install -e '.[ray]'") from e
    from bench.metrics import error_row

    started = not ray.is_initialized()
    if started:
        kw: dict[str, Any] = {"include_dashboard": False, "logging_level": "ERROR",
                              "log_to_driver": False}
        if address:
            kw["address"] = address
        else:
            kw["num_cpus"] = workers
            # Local workers import what the driver can (editable installs, plugin folders).
            path = os.pathsep.join(p for p in sys.path if p and os.path.isdir(p))
            kw["runtime_env"] = {"env_vars": {"PYTHONPATH": path, "OMP_NUM_THREADS": "1"}}
        try:
            ray.init(**kw)
        except Exception as e:
            raise BenchError(f"cannot start or reach Ray ({address or 'local'}): {e}") from e
    cpus = int(ray.cluster_resources().get("CPU", workers))
    info = {"ray_version": ray.__version__, "address": address or "local",
            "nodes": len(ray.nodes()), "cluster_cpus": cpus}
    block = ray.remote(num_cpus=1, max_retries=1)(_ray_task)
    single = ray.remote(num_cpus=1, max_retries=0)(_ray_task)
    queue: deque[tuple[Task, tuple[tuple[int, int], ...] | None]] = deque((t, None) for t in tasks)
    got: dict[str, list[EpisodeResult]] = {t.id: [] for t in tasks}
    pending: dict[Any, tuple[Task, tuple[tuple[int, int], ...] | None, float]] = {}

    def record(task: Task, results: list[EpisodeResult]) -> None:
        got[task.id] += results
        on_result(task, len(results))
        if len(got[task.id]) == len(task.episodes):
            on_task(task, got.pop(task.id))

    try:
        while queue or pending:
            while queue and len(pending) < max(1, cpus):
                task, eps = queue.popleft()
                n = len(task.episodes if eps is None else eps)
                ref = (block.remote(task) if eps is None else single.remote(task, eps))  # type: ignore[call-arg]
                pending[ref] = (task, eps, time.monotonic() + n * task.timeout_s + RAY_GRACE_S)
            now = time.monotonic()
            wait_s = max(0.0, min(d for _, _, d in pending.values()) - now)
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=min(wait_s, 1.0))
            for ref in ready:
                task, eps, _ = pending.pop(ref)
                try:
                    record(task, ray.get(ref))
                except Exception as e:
                    if eps is None:  # died twice as a block: find the guilty episode
                        queue.extendleft((task, (ep,)) for ep in reversed(task.episodes))
                        continue
                    first = str(e).strip().splitlines()[0] if str(e).strip() else ""
                    msg = f"worker process died or failed ({type(e).__name__}: {first})"
                    record(task, [EpisodeResult(ep, {**_row_head(task, ep, sd), **error_row(msg)})
                                  for ep, sd in eps])
            now = time.monotonic()
            for ref, (task, eps, deadline) in list(pending.items()):
                if now <= deadline:
                    continue
                pending.pop(ref)
                ray.cancel(ref, force=True)  # kills the worker process
                if eps is None:
                    queue.extendleft((task, (ep,)) for ep in reversed(task.episodes))
                else:
                    msg = (f"timeout: episode exceeded the wall-time limit of "
                           f"{task.timeout_s:g} s; worker replaced")
                    record(task, [EpisodeResult(ep, {**_row_head(task, ep, sd), **error_row(msg)})
                                  for ep, sd in eps])
    finally:
        if started:
            ray.shutdown()
    return info


# ---------------------------------------------------------------------------- provenance
