"""Defense plugins for the tests, loaded by ``module:Class`` like a user's: one that works
and three broken ones (the run must go on, each broken episode an error row)."""

from __future__ import annotations

import numpy as np

from bench.api import Defense


class FlagNothing(Defense):
    """Scores every box 0: the controller sees everything (a defense that costs nothing)."""

    def assess(self, perception):
        return np.zeros(len(perception.obstacles))


class NaNScores(FlagNothing):
    def assess(self, perception):
        return np.full(len(perception.obstacles), np.nan)


class WrongShape(FlagNothing):
    def assess(self, perception):
        return np.zeros(len(perception.obstacles) + 1)


class Raises(FlagNothing):
    def assess(self, perception):
        if perception.t >= 2:
            raise RuntimeError("defense exploded on purpose")
        return np.zeros(len(perception.obstacles))


class NotADefense:
    pass


class FlagEverything(FlagNothing):
    """Scores every box 1: the controller sees no obstacle at all."""

    def assess(self, perception):
        return np.ones(len(perception.obstacles))


class RecoverNaN(FlagNothing):
    def recover(self, perception):
        return np.full((1, 4), np.nan)


class RecoverFlat(FlagNothing):
    def recover(self, perception):
        return np.zeros(3)


class RecoverNowhere(FlagNothing):
    """Recovers a box where nothing real stands, every step: one false alarm a step."""

    def recover(self, perception):
        return np.array([[perception.x + 5.0, perception.y + 5.0,
                          perception.x + 5.5, perception.y + 5.5]])


class ExplodesOnBuild(FlagNothing):
    def __init__(self, **params):
        raise ZeroDivisionError("the defense's constructor failed on purpose")


class RecoverHuge(FlagNothing):
    """Recovers a 2e9 m box every step: no real obstacle is 'missed' by it, so it would
    score no false recovery, the metric gamed."""

    def recover(self, perception):
        return np.array([[-1e9, -1e9, 1e9, 1e9]])
