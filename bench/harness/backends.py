"""Where a suite's tasks run: the backend kinds, and the one interface they share.

A backend runs a list of :class:`bench.harness.tasks.Task` and reports through two
callbacks of one signature on every backend: ``on_progress(task, n)`` when ``n`` more
episodes of ``task`` are done (the progress bar), and ``on_task(task, results)`` when all
of them are (the runner commits the task's shard). ``run`` returns what the manifest
records of where the tasks ran.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Any, Protocol

from bench.errors import BenchError
from bench.harness.tasks import OnProgress, OnTask, Task


class BackendKind(StrEnum):
    LOCAL = "local"  # worker processes on this machine (bench.harness.local)
    RAY = "ray"  # a Ray cluster, started locally or joined at --address


class Backend(Protocol):
    def run(self, tasks: list[Task], on_progress: OnProgress, on_task: OnTask
            ) -> dict[str, Any]: ...


def backend_kind(name: str | BackendKind) -> BackendKind:
    """The kind for a name, or a one-line error listing the valid ones."""
    try:
        return BackendKind(name)
    except ValueError:
        raise BenchError(f"unknown backend {name!r}; valid: "
                         f"{', '.join(k.value for k in BackendKind)}") from None


def make_backend(kind: BackendKind, workers: int, address: str | None = None) -> Backend:
    """A backend of ``kind`` with ``workers`` processes (Ray: at most that many CPUs)."""
    if kind is BackendKind.LOCAL:
        from bench.harness.local import LocalPool

        return LocalPool(workers)
    from bench.harness.ray_backend import RayBackend

    return RayBackend(workers, address)
