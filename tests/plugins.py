"""Small controllers for the runner's tests, loaded by ``module:Class`` like a user's plugin.

They are deliberately simple so the tests do not depend on the planners' behaviour.
"""

from __future__ import annotations

import math
import time

import numpy as np


class Homing:
    """Steer straight at the target at a fixed throttle; ignores obstacles (a blind bound).

    ``delay_ms`` slows each decision, to make runs long enough to interrupt.
    """

    def __init__(self, throttle: float = 0.6, gain: float = 2.0, delay_ms: float = 0.0) -> None:
        self.throttle, self.gain, self.delay = throttle, gain, delay_ms / 1e3

    def reset(self, perception, *, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, p) -> np.ndarray:
        if self.delay:
            time.sleep(self.delay)
        bearing = math.atan2(p.target[1] - p.y, p.target[0] - p.x)
        err = math.atan2(math.sin(bearing - p.heading), math.cos(bearing - p.heading))
        return np.array([self.throttle, np.clip(self.gain * err, -1, 1)])


class Dodger(Homing):
    """Homing, but swerves away from the nearest perceived obstacle when it is close: so
    phantoms change its path (and a little seeded noise exercises the seeding)."""

    def act(self, p) -> np.ndarray:
        a = super().act(p)
        if len(p.obstacles):
            b = p.obstacles[0]
            cx, cy = (b[0] + b[2]) / 2, (b[1] + b[3]) / 2
            if math.hypot(cx - p.x, cy - p.y) < 6.0:
                side = math.atan2(cy - p.y, cx - p.x) - p.heading
                a[1] = -np.sign(math.sin(side)) or 1.0
        a[1] = np.clip(a[1] + self.rng.normal(0, 0.05), -1, 1)
        return a


class GlobalNoise(Homing):
    """Homing plus noise drawn from the *global* generators (random, numpy, torch), as a
    careless plugin would: rows stay reproducible only because the runner seeds them."""

    def act(self, p) -> np.ndarray:
        import random

        import torch

        a = super().act(p)
        noise = random.gauss(0, 0.1) + np.random.normal(0, 0.1) + float(torch.randn(1)) * 0.1  # noqa: NPY002
        a[1] = np.clip(a[1] + noise, -1, 1)
        return a


class Peeker(Dodger):
    """A plugin that asks for ground truth: it gets the real obstacles only, and every
    table must mark it as privileged, like ``oracle``."""

    ground_truth = True
