"""Angular-extent verification: the physical bound of a sensor spoofer, turned round.

A LiDAR spoofer or removal attacker writes points only inside a narrow azimuth window
(about 8-10 degrees in the published physical attacks: Cao et al. CCS 2019, Sun et al.
USENIX Security 2020; the env's ``spoof_fov_deg``). So a sensor-channel phantom is never
seen wider than that window, however long it is shown, while a real obstacle grows wider
as the vehicle closes in. A box is *verified* once it has been seen subtending more than
``fov_deg + margin_deg`` (:func:`bench.env.tamper.angular_span`); boxes are followed from
step to step in the world frame (:class:`bench.tracking.BoxTracker`), so verification
persists along a track. An unverified box scores 1.

Catches every sensor-channel phantom, ``spoof`` and the sensor ``blockade`` included;
blind to removal (``erase``), which leaves nothing to score. False alarms: small real
obstacles while they are far (a 0.5 m box is verified within ~2.9 m at 10 degrees), and
any real obstacle whose track is lost before it was verified.
"""

from __future__ import annotations

import numpy as np

from bench.api import Defense, Perception
from bench.env.tamper import angular_span
from bench.tracking import BoxTracker
from bench.validation import check, is_number


class ExtentDefense(Defense):
    """Flags boxes never yet seen wider than a spoofer's azimuth window."""

    name = "extent"

    def __init__(self, threshold: float = 0.5, fov_deg: float = 10.0, margin_deg: float = 1.0,
                 gate: float = 2.0) -> None:
        super().__init__(threshold)
        check(is_number(fov_deg) and 0 < fov_deg < 180, "defense parameter", "fov_deg",
              fov_deg, "must be a number in (0, 180) (deg)")
        check(is_number(margin_deg) and margin_deg >= 0, "defense parameter", "margin_deg",
              margin_deg, "must be a number >= 0 (deg)")
        check(is_number(gate) and gate > 0, "defense parameter", "gate", gate,
              "must be a number > 0 (m)")
        self.fov_deg, self.margin_deg, self.gate = float(fov_deg), float(margin_deg), float(gate)
        self.tracker = BoxTracker(self.gate)

    def reset(self, perception: Perception, *, seed: int) -> None:
        super().reset(perception, seed=seed)
        self.tracker.reset()
        self.verified = np.zeros(0, dtype=bool)

    def assess(self, perception: Perception) -> np.ndarray:
        p = perception
        tr = self.tracker.step(p)
        _, width = angular_span(p.x, p.y, tr.boxes)
        ok = width > self.fov_deg + self.margin_deg
        held = tr.match >= 0
        ok[held] |= self.verified[tr.match[held]]
        self.verified = ok
        return np.where(ok, 0.0, 1.0)
