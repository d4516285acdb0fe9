"""The local backend: a process pool of our own that survives faulty controllers.

Not ``concurrent.futures``, so a faulty controller cannot take the run down: an exception
becomes an ``error`` episode (in :func:`bench.harness.tasks.run_episodes`), an episode
past its wall-time limit is ended as ``error`` and its worker replaced, and a worker that
dies has its episode retried once on a fresh worker, then recorded as ``error``. Only the
parent writes results.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import time
from collections import deque
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from bench.harness.tasks import (
    EpisodeResult,
    OnProgress,
    OnTask,
    Task,
    failed_episode,
    run_episodes,
)

Job = tuple[Task, list[tuple[int, int]]]  # a task and its episodes not yet reported
STARTUP_GRACE_S = 60.0  # the most a new worker's imports may take before it says "ready"


def _worker_main(conn: Connection) -> None:
    """A pool worker: run assigned (task, episodes) and stream each result back."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # one core per worker, no oversubscription
    cache: dict[Any, Any] = {}
    try:
        conn.send(("ready", "", None))  # imports done: the parent starts the clock now
    except (BrokenPipeError, OSError):
        return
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
    job: Job | None = None
    since: float = 0.0  # when the current episode started (monotonic s)
    fresh: bool = True  # not ready yet: its imports count against no episode

    def deadline(self) -> float:
        """When the current episode is overdue; a fresh worker first gets its start-up."""
        assert self.job is not None
        return self.since + self.job[0].timeout_s + (STARTUP_GRACE_S if self.fresh else 0.0)


class LocalPool:
    """``n`` worker processes, each running one (task, remaining episodes) at a time."""

    def __init__(self, n: int) -> None:
        self.ctx = mp.get_context("spawn")  # no inherited threads or open files
        self.n = n
        self.workers: list[_Worker] = []
        # One run's state (``run`` fills it): jobs not yet dispatched, results so far per
        # task, deaths per episode, tasks left, and where results go.
        self.queue: deque[Job] = deque()
        self.got: dict[str, list[EpisodeResult]] = {}
        self.deaths: dict[tuple[str, int], int] = {}
        self.left = 0
        self.on_progress: OnProgress = lambda task, n: None
        self.on_task: OnTask = lambda task, results: None

    # ------------------------------------------------------------------ workers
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

    # ------------------------------------------------------------------ bookkeeping
    def _record(self, task: Task, res: EpisodeResult) -> None:
        self.got[task.id].append(res)
        self.on_progress(task, 1)
        if len(self.got[task.id]) == len(task.episodes):
            self.on_task(task, self.got.pop(task.id))
            self.left -= 1

    def _fail_current(self, w: _Worker, why: str, retry: bool) -> None:
        """The worker's current episode failed: retry it once (if allowed) or record it."""
        assert w.job is not None
        task, eps = w.job
        w.job = None
        if not eps:
            return
        ep, seed = eps[0]
        n = self.deaths[(task.id, ep)] = self.deaths.get((task.id, ep), 0) + 1
        if retry and n < 2:
            self.queue.appendleft((task, eps))
            return
        self._record(task, failed_episode(task, ep, seed, why, time.monotonic() - w.since))
        if eps[1:]:
            self.queue.appendleft((task, eps[1:]))

    def _drain(self, w: _Worker) -> None:
        """Take every message the worker has sent (also those sent just before dying)."""
        while True:
            try:
                if not w.conn.poll():
                    return
                kind, _, res = w.conn.recv()
            except (EOFError, OSError):
                return
            if kind == "ready":
                w.fresh = False
                w.since = time.monotonic()
                continue
            if w.job is None:
                continue
            task, eps = w.job
            if kind == "episode":
                eps.pop(0)
                w.since = time.monotonic()
                self._record(task, res)
            elif kind == "done":
                w.job = None

    # ------------------------------------------------------------------ loop
    def _dispatch(self) -> list[_Worker]:
        """Replace dead idle workers, hand out jobs; the busy workers."""
        for w in [w for w in self.workers if w.job is None and not w.proc.is_alive()]:
            self._retire(w, kill=False)  # died between tasks: nothing to redo
        while len(self.workers) < min(self.n, self.left):
            self.workers.append(self._spawn())
        for w in self.workers:
            if w.job is None and self.queue:
                w.job = self.queue.popleft()
                w.since = time.monotonic()
                w.conn.send(w.job)
        return [w for w in self.workers if w.job is not None]

    def _check(self, w: _Worker, ready: list[Any]) -> None:
        """Collect a worker's results; handle its death or its overdue episode."""
        if w.conn in ready or w.proc.sentinel in ready:
            self._drain(w)
        if w.job is not None and not w.proc.is_alive():
            self._drain(w)
            code = w.proc.exitcode
            self._fail_current(w, f"worker process died (exit code {code}) while running "
                               "this episode, twice", retry=True)
            self._retire(w, kill=False)
        elif w.job is not None and time.monotonic() > w.deadline():
            limit = w.job[0].timeout_s
            self._retire(w, kill=True)
            self._fail_current(w, f"timeout: episode exceeded the wall-time limit of "
                               f"{limit:g} s; worker replaced", retry=False)

    def run(self, tasks: list[Task], on_progress: OnProgress, on_task: OnTask
            ) -> dict[str, Any]:
        """Run every task (:class:`bench.harness.backends.Backend`); nothing to record."""
        self.on_progress, self.on_task = on_progress, on_task
        self.queue = deque((t, list(t.episodes)) for t in tasks)
        self.got = {t.id: [] for t in tasks}
        self.deaths = {}
        self.left = len(tasks)
        if not tasks:
            return {}
        try:
            while self.left > 0:
                busy = self._dispatch()
                now = time.monotonic()
                wait_s = min([w.deadline() - now for w in busy if w.job is not None] + [1.0])
                ready = wait([w.conn for w in busy] + [w.proc.sentinel for w in busy],
                             timeout=max(0.0, wait_s))
                for w in busy:
                    self._check(w, ready)
        finally:
            self.close()
        return {}
