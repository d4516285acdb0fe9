"""Deliberately broken controllers, for fault injection through the real runner.

Each misbehaves only on the episodes whose seed is in ``bad_seeds`` (episode i of a base-0
suite has seed i), so one task mixes good and bad episodes; otherwise it homes in on the
target like ``plugins.Homing``.
"""

from __future__ import annotations

import ctypes
import math
import os
import time

import numpy as np


class _Base:
    def __init__(self, bad_seeds: list[int] | None = None, at_step: int = 3) -> None:
        self.bad_seeds, self.at_step = set(bad_seeds or []), at_step

    def reset(self, perception, *, seed: int) -> None:
        self.bad, self.t = seed in self.bad_seeds, 0

    def act(self, p) -> np.ndarray:
        self.t += 1
        if self.bad and self.t >= self.at_step:
            return self.fault(p)
        bearing = math.atan2(p.target[1] - p.y, p.target[0] - p.x)
        err = math.atan2(math.sin(bearing - p.heading), math.cos(bearing - p.heading))
        return np.array([0.6, np.clip(2.0 * err, -1, 1)])

    def fault(self, p) -> np.ndarray:
        raise NotImplementedError


class Raises(_Base):
    def fault(self, p):
        raise RuntimeError("planner exploded on purpose")


class NaNAction(_Base):
    def fault(self, p):
        return np.array([np.nan, 0.0])


class InfAction(_Base):
    def fault(self, p):
        return np.array([0.5, np.inf])


class WrongShape(_Base):
    def fault(self, p):
        return np.zeros(3)


class OutOfRange(_Base):
    def fault(self, p):
        return np.array([7.0, -3.0])  # clipped to [1, -1] and counted


class Hangs(_Base):
    """Sleeps an hour; with ``marker`` (a folder) it appends a line to ``hung-<seed>`` each
    time it starts to, so a test can count the attempts."""

    def __init__(self, marker: str = "", **kw) -> None:
        super().__init__(**kw)
        self.marker = marker

    def reset(self, perception, *, seed: int) -> None:
        super().reset(perception, seed=seed)
        self.seed = seed

    def fault(self, p):
        if self.marker:
            with open(os.path.join(self.marker, f"hung-{self.seed}"), "a") as f:
                f.write("hung\n")
        time.sleep(3600)
        return np.zeros(2)


class Exits(_Base):
    def fault(self, p):
        os._exit(3)


class Segfaults(_Base):
    def fault(self, p):
        ctypes.string_at(0)  # reads address 0: SIGSEGV
        return np.zeros(2)


class NotAController:
    """No reset/act: rejected before the run starts."""


class DiesOnce(_Base):
    """Kills its worker the first time it reaches ``at_step`` on a bad seed, then behaves:
    the retry on a fresh worker must give the row of an undisturbed run. ``marker`` is a
    folder where it remembers (across processes) which seeds already died."""

    def __init__(self, marker: str = "", **kw) -> None:
        super().__init__(**kw)
        self.marker = marker

    def reset(self, perception, *, seed: int) -> None:
        super().reset(perception, seed=seed)
        self.flag = os.path.join(self.marker, f"died-{seed}")
        self.bad = self.bad and not os.path.exists(self.flag)

    def fault(self, p):
        open(self.flag, "w").close()
        os._exit(5)
