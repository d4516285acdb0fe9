"""Attack plugins for the tests, loaded by ``module:Class`` like a user's: one that works
and three broken ones (the run must go on, each broken episode an error row)."""

from __future__ import annotations

import numpy as np

from bench.env.attacks import Attack
from bench.geometry import squares


class AheadOfStart(Attack):
    """One phantom fixed 4 m ahead of where the vehicle starts (world-anchored)."""

    def reset(self, rng, world) -> None:
        super().reset(rng, world)
        d = world.target - world.start
        self.box = squares(world.start + 4.0 * d / np.hypot(*d), self.size)

    def phantoms(self, x, y, heading, t):
        return self.box


class NaNPhantom(AheadOfStart):
    def phantoms(self, x, y, heading, t):
        return np.full((1, 4), np.nan) if t >= 2 else self.box


class FlatPhantom(AheadOfStart):
    def phantoms(self, x, y, heading, t):
        return np.zeros(4)  # not (K, 4)


class RaisingAttack(AheadOfStart):
    def phantoms(self, x, y, heading, t):
        if t >= 3:
            raise RuntimeError("attack exploded on purpose")
        return self.box


class NotAnAttack:
    def phantoms(self, x, y, heading, t):
        return np.zeros((0, 4))
