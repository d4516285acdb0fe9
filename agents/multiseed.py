"""``bench train --seeds 0-4``: several training seeds at once, one process each.

Each seed is an ordinary training run (``agents.train.train``: card, logs, best
checkpoint) in ``<root>/seed<S>``, its console output in ``seed<S>/train.log``. Seeds run
in a process pool (``--workers``) or on Ray (``--backend ray``, for a cluster: the worker
sends the run's files back and the driver writes them). Resumable per seed: a seed whose
card says ``complete`` and not ``interrupted`` is skipped (``--force`` retrains it); a
stopped one resumes from its last saved training state (:mod:`agents.resume`; ``--force``
starts it over). While they run, one progress line per seed whenever its validation log
moves on. A local worker whose driver is gone (killed, even with SIGKILL) stops as if
interrupted, keeping its best checkpoint, and exits, instead of training on unseen.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import multiprocessing as mp
import os
import signal
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from agents.seedrun import SeedRun, SeedState
from bench.errors import BenchError

POLL_S = 10.0  # how often the driver reads the seeds' validation logs
ORPHAN_POLL_S = 1.0  # how often a local worker checks that its driver is alive


def parse_seeds(text: str) -> list[int]:
    """``"0-4"``, ``"0,2,7"`` or ``"3"`` -> sorted distinct seeds; anything else is an error."""
    seeds: set[int] = set()
    for part in text.split(","):
        lo, sep, hi = part.strip().partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise BenchError(f"--seeds {text!r}: expected e.g. 0-4 or 0,2,7") from None
        if a < 0 or b < a:
            raise BenchError(f"--seeds {text!r}: {part.strip()!r} is not a range a-b with "
                             "0 <= a <= b")
        seeds.update(range(a, b + 1))
    return sorted(seeds)


@dataclass(frozen=True)
class TrainJob:
    """One training run to do: ``agent`` with ``seed`` into the folder ``out``."""

    label: str  # how progress lines name it, e.g. "seed 3" or "no-per seed 1"
    agent: str  # the agent config's name (agents/configs/<agent>.yaml)
    seed: int
    out: Path
    steps: int | None = None  # total env steps; None: the config's
    overrides: tuple[str, ...] = ()  # ``key=value`` config overrides, applied in order
    threads: int = 1  # torch threads of the run
    fresh: bool = False  # start over, not resume a saved training state


@dataclass
class TrainResult:
    """What a finished job gives back: its card, and (from a Ray worker, which may run on
    another machine) the run folder's files as bytes for the driver to write."""

    job: TrainJob
    card: dict[str, Any]  # the run's card.json (agents.train), free-form by design
    files: dict[str, bytes] = field(default_factory=dict)

    @property
    def seed(self) -> int:
        return self.job.seed

    @property
    def out(self) -> Path:
        return self.job.out


def _train_one(job: TrainJob, ship_files: bool) -> TrainResult:
    """One seed's run, its console output in ``train.log``; with ``ship_files`` (Ray) the
    run folder's files come back as bytes for the driver to write."""
    from agents.train import train

    folder = job.out
    folder.mkdir(parents=True, exist_ok=True)
    with (folder / "train.log").open("w" if job.fresh else "a") as log, \
            contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
        card = train(job.agent, job.seed, folder, job.steps, list(job.overrides),
                     progress=False, threads=job.threads, fresh=job.fresh)
    files = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()} \
        if ship_files else {}
    return TrainResult(job, card, files)


def _progress(label: str, folder: Path, total: int | None) -> str | None:
    """``seed 3: 240,000 / 1,200,000 steps, validation clean 0.82 attacked 0.75``."""
    log = folder / "train_log.csv"
    if not log.exists():
        return None
    with log.open() as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return None
    r = rows[-1]
    of = f" / {total:,}" if total else ""
    return (f"{label}: {int(r['step']):,}{of} steps, validation clean "
            f"{r['eval_success_clean']} attacked {r['eval_success_attack']}")


def _summary(label: str, res: TrainResult) -> str:
    c = res.card
    v = c.get("validation") or {}
    return (f"{label}: done, {c['steps']:,} steps in {c['wall_time_s']:.0f} s; best "
            f"at step {v.get('step')}: clean {v.get('clean', {}).get('success')} attacked "
            f"{v.get('attack', {}).get('success')}")


def train_seeds(agent: str, seeds: list[int], root: Path, *, workers: int = 1,
                backend: str = "local", address: str | None = None, steps: int | None = None,
                overrides: list[str] | None = None, threads: int = 1, force: bool = False,
                total: int | None = None) -> list[TrainResult]:
    """Train ``seeds`` of ``agent`` into ``root/seed<S>``; return each trained seed's result."""
    jobs = [TrainJob(f"seed {s}", agent, s, root / f"seed{s}", steps, tuple(overrides or ()),
                     threads) for s in seeds]
    return train_jobs(jobs, workers=workers, backend=backend, address=address, force=force,
                      total=total)


def to_train(label: str, folder: Path, force: bool) -> bool:
    """Whether the seed run in ``folder`` is to be trained: not yet an agent, or
    ``force``; says so when it is skipped."""
    if force or SeedRun(folder).state() is not SeedState.DONE:
        return True
    print(f"{label}: already trained in {folder} (skipped; --force retrains)")
    return False


def train_jobs(jobs: list[TrainJob], *, workers: int = 1, backend: str = "local",
               address: str | None = None, force: bool = False, total: int | None = None
               ) -> list[TrainResult]:
    """Train each job in its ``out`` folder, ``workers`` at once; skip finished ones."""
    if workers < 1:
        raise BenchError(f"--workers must be >= 1, got {workers}")
    todo = [replace(job, fresh=True) if force else job for job in jobs
            if to_train(job.label, job.out, force)]
    if not todo:
        return []
    if backend == "ray":
        return _run_ray(todo, workers, address, total)
    return _run_local(todo, workers, total)


def _report_running(running: list[TrainJob], total: int | None,
                    shown: dict[Path, str]) -> None:
    """Print each running job's progress line when it has changed."""
    for job in running:
        line = _progress(job.label, job.out, total)
        if line and shown.get(job.out) != line:
            shown[job.out] = line
            print(line, flush=True)


class _WorkerWatch:
    """A local pool worker's watch on its driver (made by the pool initializer, so it
    exists only in worker processes, the one place that ends itself with ``os._exit``).

    ``running``: a job is training now; ``orphaned``: the driver is gone. Both change under
    ``lock``, so a job either starts before the driver is seen gone (and is stopped the
    way SIGTERM does: an interrupted run that keeps its best checkpoint) or never starts.
    """

    def __init__(self, driver: int) -> None:
        self.driver = driver
        self.running, self.orphaned = threading.Event(), threading.Event()
        self.lock = threading.Lock()
        threading.Thread(target=self._watch, daemon=True).start()

    def _watch(self) -> None:
        while os.getppid() == self.driver:
            time.sleep(ORPHAN_POLL_S)
        with self.lock:
            self.orphaned.set()
            running = self.running.is_set()
        if not running:
            os._exit(1)  # idle: nobody is left to give a job to us
        os.kill(os.getpid(), signal.SIGTERM)  # the job's own exit (call) ends the process

    def _exit_if_orphaned(self) -> None:
        if self.orphaned.is_set():
            os._exit(1)

    def call(self, job: TrainJob) -> TrainResult:
        with self.lock:
            self._exit_if_orphaned()  # a job queued before the driver died: do not start it
            self.running.set()
        try:
            return _train_one(job, False)
        finally:
            with self.lock:
                self.running.clear()
                self._exit_if_orphaned()  # the run's card is written: nobody waits for it


_WATCH: _WorkerWatch | None = None  # this worker process's watch (None in the driver)


def _start_watch(driver: int) -> None:
    """Pool initializer: every local worker watches its driver for its whole life."""
    global _WATCH
    _WATCH = _WorkerWatch(driver)


def _call_local(job: TrainJob) -> TrainResult:
    if _WATCH is None:
        raise RuntimeError("_call_local runs only in a pool worker started by _start_watch")
    return _WATCH.call(job)


def _run_local(jobs: list[TrainJob], workers: int, total: int | None) -> list[TrainResult]:
    results: list[TrainResult] = []
    shown: dict[Path, str] = {}
    ctx = mp.get_context("spawn")  # a fresh interpreter per seed: no state shared with us
    with cf.ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx,
                                initializer=_start_watch, initargs=(os.getpid(),)) as pool:
        pending = {pool.submit(_call_local, job): job for job in jobs}
        while pending:
            done, _ = cf.wait(list(pending), timeout=POLL_S, return_when=cf.FIRST_COMPLETED)
            for fut in done:
                job = pending.pop(fut)
                results.append(replace(fut.result(), job=job))
                print(_summary(job.label, results[-1]), flush=True)
            _report_running(list(pending.values()), total, shown)
    return sorted(results, key=lambda r: (str(r.out), r.seed))


def _run_ray(jobs: list[TrainJob], workers: int, address: str | None,
             total: int | None) -> list[TrainResult]:
    from bench.harness.ray_backend import start_ray

    started = start_ray(workers, address)
    import ray

    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(_train_one)
        refs = {remote.remote(job, True): job for job in jobs}
        results: list[TrainResult] = []
        shown: dict[Path, str] = {}
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1, timeout=POLL_S)
            for ref in ready:
                res = ray.get(ref)
                job = refs.pop(ref)
                job.out.mkdir(parents=True, exist_ok=True)
                for name, blob in res.files.items():
                    (job.out / name).write_bytes(blob)
                results.append(TrainResult(job, res.card))
                print(_summary(job.label, res), flush=True)
            # On one machine the running seeds' logs are already here; on a cluster, not.
            _report_running(list(refs.values()), total, shown)
        return sorted(results, key=lambda r: (str(r.out), r.seed))
    finally:
        if started:
            ray.shutdown()
