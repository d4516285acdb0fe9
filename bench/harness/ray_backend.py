"""The Ray backend: the same tasks as Ray remote tasks; the driver commits the shards.

Faults, as in the local pool: a block whose worker died (Ray retries it once) or that ran
past its episodes' wall-time limits is cancelled and split into one Ray task per episode,
so only the guilty episode becomes an ``error`` row (a block of one episode is that
episode: its row is the error at once, not after a rerun). At most as many tasks as CPUs are in
flight, so a task's deadline counts from about when it starts; the workers are started
(and have imported the harness) before the first task is submitted.

Without an address a fresh local Ray is started (``address="local"``), never a cluster
the machine happens to know from an earlier ``ray start``; with one, the address is
checked to answer within seconds before Ray is asked to join it.
"""

from __future__ import annotations

import os
import socket
import sys
import time
from collections import deque
from typing import Any

from bench.errors import BenchError
from bench.harness.tasks import (
    EpisodeResult,
    OnProgress,
    OnTask,
    Task,
    failed_episode,
    run_episodes,
)

RAY_GRACE_S = 5.0  # allowance on top of the per-episode limits (scheduling, a fresh worker)
WARM_UP_TIMEOUT_S = 120.0  # the most the workers may take to start before the first task
CONNECT_TIMEOUT_S = 5.0  # an --address that does not answer in this time is an error
Episodes = tuple[tuple[int, int], ...] | None  # None: the whole task


def _ray_task(task: Task, episodes: Episodes = None) -> list[EpisodeResult]:
    return list(run_episodes(task, episodes))


def _warm_up() -> int:
    """Runs once per worker before any task: its imports are done (this module imported
    the harness) and do not count against the first episodes' time limits."""
    return os.getpid()


def check_address(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Fail fast, naming the address, when nothing listens at HOST:PORT."""
    host, sep, port = address.rpartition(":")
    if address.startswith("ray://") or not sep:
        return  # a client URL or a bare name: leave it to Ray
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout):
            pass
    except (OSError, ValueError) as e:
        raise BenchError(f"no Ray cluster answers at {address} ({e}); start one with "
                         "'ray start --head' or leave out --address for a local Ray") from e


def start_ray(workers: int, address: str | None) -> bool:
    """Connect to (or start) Ray; True when this call started it (and must shut it down)."""
    try:
        import ray
    except ImportError as e:
        raise BenchError("the Ray backend needs Ray: pip install -e '.[ray]'") from e
    if ray.is_initialized():
        return False
    kw: dict[str, Any] = {"include_dashboard": False, "logging_level": "ERROR",
                          "log_to_driver": False}
    if address:
        check_address(address)
        kw["address"] = address
    else:
        kw.update(address="local", num_cpus=workers)
        # Local workers import what the driver can (editable installs, plugin folders).
        path = os.pathsep.join(p for p in sys.path if p and os.path.isdir(p))
        kw["runtime_env"] = {"env_vars": {"PYTHONPATH": path, "OMP_NUM_THREADS": "1"}}
    try:
        ray.init(**kw)
    except Exception as e:
        first = " ".join(str(e).split())[:300]
        raise BenchError(f"cannot start or reach Ray ({address or 'local'}): {first}") from e
    return True


class _RayRun:
    """The driver's loop: submit within the CPU budget, collect, split failures."""

    def __init__(self, ray: Any, tasks: list[Task], cpus: int,
                 on_progress: OnProgress, on_task: OnTask) -> None:
        self.ray, self.cpus = ray, max(1, cpus)
        self.on_progress, self.on_task = on_progress, on_task
        self.block = ray.remote(num_cpus=1, max_retries=1)(_ray_task)
        self.single = ray.remote(num_cpus=1, max_retries=0)(_ray_task)
        self.queue: deque[tuple[Task, Episodes]] = deque((t, None) for t in tasks)
        self.got: dict[str, list[EpisodeResult]] = {t.id: [] for t in tasks}
        self.pending: dict[Any, tuple[Task, Episodes, float]] = {}

    def record(self, task: Task, results: list[EpisodeResult]) -> None:
        self.got[task.id] += results
        self.on_progress(task, len(results))
        if len(self.got[task.id]) == len(task.episodes):
            self.on_task(task, self.got.pop(task.id))

    def split(self, task: Task) -> None:
        """Run a failed block again, one Ray task per episode, to find the guilty one."""
        self.queue.extendleft((task, (ep,)) for ep in reversed(task.episodes))

    def submit(self) -> None:
        while self.queue and len(self.pending) < self.cpus:
            task, eps = self.queue.popleft()
            n = len(task.episodes if eps is None else eps)
            ref = self.block.remote(task) if eps is None else self.single.remote(task, eps)
            self.pending[ref] = (task, eps, time.monotonic() + n * task.timeout_s + RAY_GRACE_S)

    def fail(self, task: Task, eps: Episodes, msg: str) -> None:
        """A block of several episodes that failed runs again one task per episode; a
        block of one, or one such task, is its episodes' ``error`` rows."""
        if eps is None and len(task.episodes) > 1:
            self.split(task)
            return
        self.record(task, [failed_episode(task, ep, sd, msg)
                           for ep, sd in (task.episodes if eps is None else eps)])

    def collect(self, ref: Any) -> None:
        task, eps, _ = self.pending.pop(ref)
        try:
            self.record(task, self.ray.get(ref))
        except Exception as e:  # died twice (Ray retries a block once) or raised
            first = str(e).strip().splitlines()[0] if str(e).strip() else ""
            self.fail(task, eps, f"worker process died or failed ({type(e).__name__}: "
                                 f"{first})")

    def expire(self) -> None:
        now = time.monotonic()
        for ref, (task, eps, deadline) in list(self.pending.items()):
            if now <= deadline:
                continue
            self.pending.pop(ref)
            self.ray.cancel(ref, force=True)  # kills the worker process
            self.fail(task, eps, f"timeout: episode exceeded the wall-time limit of "
                                 f"{task.timeout_s:g} s; worker replaced")

    def warm_up(self) -> None:
        warm = self.ray.remote(num_cpus=1)(_warm_up)
        self.ray.get([warm.remote() for _ in range(self.cpus)], timeout=WARM_UP_TIMEOUT_S)

    def run(self) -> None:
        self.warm_up()
        while self.queue or self.pending:
            self.submit()
            wait_s = max(0.0, min(d for _, _, d in self.pending.values()) - time.monotonic())
            ready, _ = self.ray.wait(list(self.pending), num_returns=1,
                                     timeout=min(wait_s, 1.0))
            for ref in ready:
                self.collect(ref)
            self.expire()


class RayBackend:
    """Tasks on Ray (:class:`bench.harness.backends.Backend`): a local Ray started for the
    run, or the cluster at ``address``; at most ``workers`` tasks at once."""

    def __init__(self, workers: int, address: str | None = None) -> None:
        self.workers, self.address = workers, address

    def run(self, tasks: list[Task], on_progress: OnProgress, on_task: OnTask
            ) -> dict[str, Any]:
        """Run the tasks; returns what the manifest records of the cluster."""
        started = start_ray(self.workers, self.address)
        import ray

        try:
            cpus = int(ray.cluster_resources().get("CPU", self.workers))
            info = {"ray_version": ray.__version__, "address": self.address or "local",
                    "nodes": len(ray.nodes()), "cluster_cpus": cpus}
            _RayRun(ray, tasks, cpus, on_progress, on_task).run()
        finally:
            if started:
                ray.shutdown()
        return {"ray": info}
