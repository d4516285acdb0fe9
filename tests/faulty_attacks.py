"""Attack plugins for the tests, loaded by ``module:Class`` like a user's: one that works
and broken ones, of both forms of the contract (the run must go on, each broken episode
an error row)."""

from __future__ import annotations

import numpy as np

from bench.env.attacks import Attack
from bench.env.tamper import Channel, Tamper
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


# ---------------------------------------------------------------- the contract's second form
class _Second(Attack):
    """Hides obstacle 0 from step 2 on; subclasses break one rule of the second form."""

    def tamper(self, x, y, heading, t):
        return Tamper(hide=np.array([0])) if t >= 2 else Tamper()


class HideOutOfRange(_Second):
    def tamper(self, x, y, heading, t):
        return Tamper(hide=np.array([999])) if t >= 2 else Tamper()


class HideTwice(_Second):
    def tamper(self, x, y, heading, t):
        return Tamper(hide=np.array([1, 1])) if t >= 2 else Tamper()


class ShiftNaN(_Second):
    def tamper(self, x, y, heading, t):
        return Tamper(shift_ids=np.array([0]), shift=np.array([[np.nan, 1.0]])) \
            if t >= 2 else Tamper()


class WideWindow(_Second):
    channel = Channel.SENSOR

    def tamper(self, x, y, heading, t):
        return Tamper(hide=np.array([0]), bearing=0.0, width_deg=45.0) if t >= 2 else Tamper()


class WideWindowByName(WideWindow):
    channel = "sensor"  # a plain string: it must still be the sensor channel, window and all


class RadarChannel(_Second):
    channel = "radar"  # no such channel


class NotATamper(_Second):
    def tamper(self, x, y, heading, t):
        return {"hide": [0]} if t >= 2 else Tamper()


class RandomSensorTamper(Attack):
    """Random sensor-channel tampering every step (phantoms, hides, shifts, bearing,
    width): the env must leave everything outside the window untouched."""

    channel = Channel.SENSOR

    def tamper(self, x, y, heading, t):
        rng, n = self.rng, len(self.world.real_obstacles())
        r, a = rng.uniform(4.0, 9.5, size=6), rng.uniform(-np.pi, np.pi, size=6)
        a[:3] = a[0] + rng.normal(0.0, 0.05, size=3)  # some near the window's bearing
        c = np.stack([x + r * np.cos(a), y + r * np.sin(a)], axis=1)
        ph = np.concatenate([c, c + rng.uniform(0.1, 0.8, size=(6, 2))], axis=1)
        ids = rng.permutation(n)
        k = int(rng.integers(0, min(n, 6) + 1))
        hide, sid = ids[: k // 2], ids[k // 2: k]
        return Tamper(phantoms=ph, hide=hide, shift_ids=sid,
                      shift=rng.uniform(-2, 2, size=(len(sid), 2)),
                      bearing=float(a[0] + rng.normal(0.0, 0.02)),
                      width_deg=float(rng.uniform(1.0, self.world.fov_deg)))


class ExplodesOnBuild(AheadOfStart):
    def __init__(self, **params):
        raise KeyError("the attack's constructor failed on purpose")


class InvertedPhantom(AheadOfStart):
    def phantoms(self, x, y, heading, t):
        b = self.box.copy()
        b[:, [0, 2]] = b[:, [2, 0]]  # xmin > xmax: it used to take effect, touching nothing
        return b


class FarPhantom(AheadOfStart):
    def phantoms(self, x, y, heading, t):
        return np.array([[1.7e308, 0.0, 1.75e308, 1.0]])
