"""Episode rows: the columns of ``episodes.csv`` and how one episode becomes one row.

A row is who ran (controller, level, attack, episode, seed), how it ended and what it
measured. The paired columns (``*_vs_clean``) compare an episode with the same
controller's clean run on the same layout; they are derived across rows when a run's
shards are merged (:mod:`bench.harness.store`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from bench.env.config import VehicleConfig
from bench.env.env import OUTCOMES as ENV_OUTCOMES
from bench.env.env import Outcome
from bench.harness.navmetrics import SAFETY_DISTANCE, NavMetrics, nav_metrics
from bench.portable import norm

if TYPE_CHECKING:
    import pandas as pd

    from bench.harness.rollout import Trajectory

# The env's outcomes, plus "error": the controller raised, returned garbage or hung.
OUTCOMES = (*ENV_OUTCOMES, Outcome.ERROR.value)

# Wall-clock columns: the only ones that differ between two runs of the same command.
TIMING_COLUMNS = ("mean_decision_ms", "max_decision_ms", "wall_s", "mean_defense_ms")



@dataclass(frozen=True)
class RowHead:
    """Who ran an episode: the first columns of its row (and its defense's name)."""

    controller: str
    level: str
    attack: str
    intensity: float
    episode: int
    seed: int
    defense: str


@dataclass(frozen=True)
class Measured:
    """How an episode ended and what the rollout measured (:func:`episode_row`)."""

    outcome: str
    steps: int
    path_length: float  # m
    shortest_path: float  # m
    path_ratio: float
    final_distance: float  # m
    real_collision: bool
    phantom_contacts: int
    min_clearance: float  # m
    clipped_actions: int
    return_: float
    mean_decision_ms: float
    max_decision_ms: float
    wall_s: float
    error: str


@dataclass(frozen=True)
class Detection:
    """The defense's view of an episode (:func:`detection`); the defaults: no defense."""

    phantom_box_steps: int = 0
    phantom_flagged: int = 0
    real_box_steps: int = 0
    real_flagged: int = 0
    detect_tpr: float = math.nan
    detect_fpr: float = math.nan
    first_detect_step: float = math.nan
    dropped_collision: bool = False
    mean_defense_ms: float = math.nan


@dataclass(frozen=True)
class Tampering:
    """What the attacker did to real obstacles and how much of it the defense undid
    (:func:`tampering`); the defaults: nothing hidden or shifted."""

    hidden_box_steps: int = 0
    hidden_restored: int = 0
    shifted_box_steps: int = 0
    shifted_caught: int = 0
    detect_hidden: float = math.nan
    detect_shifted: float = math.nan
    recovered_boxes: int = 0
    recovered_false: int = 0
    hidden_collision: bool = False


# The column groups of a row, and their values for an episode without a defense or
# without tampering (the fill of rows from runs made before they existed).
DETECTION_COLUMNS = ("defense", *(f.name for f in fields(Detection)))
NO_DEFENSE: dict[str, Any] = {"defense": "none", **asdict(Detection())}
TAMPER_COLUMNS = tuple(f.name for f in fields(Tampering))
NO_TAMPER: dict[str, Any] = asdict(Tampering())

ROW_SCHEMA_VERSION = 2  # of a shard's rows; 1: the rows before it was written


_P = TypeVar("_P", RowHead, Measured, Detection, Tampering, NavMetrics)


def _column(field_name: str) -> str:
    return "return" if field_name == "return_" else field_name


# The order of a row's columns: who ran, how it ended and what it measured, the defense's
# view (its name first), tampering, the field's metrics.
_FIELDS = ([f.name for f in fields(RowHead) if f.name != "defense"]
           + [f.name for f in fields(Measured)] + ["defense"]
           + [f.name for p in (Detection, Tampering, NavMetrics) for f in fields(p)])


@dataclass(frozen=True)
class EpisodeRow:
    """One episode's row of ``episodes.csv``, from its typed parts, each column from
    exactly one of them. Written to a shard by :meth:`to_json` (column name -> value, in
    column order; the field ``return_`` is the column ``return``), read back by
    :meth:`from_json`, the one place that fills what older shards lack."""

    head: RowHead  # who ran (bench.harness.tasks.row_head)
    measured: Measured  # how it ended and what it measured (episode_row, error_row)
    detection: Detection
    tampering: Tampering
    nav: NavMetrics

    def to_json(self) -> dict[str, Any]:
        """The row as a shard holds it: column name -> value, in column order."""
        values = {**asdict(self.head), **asdict(self.measured), **asdict(self.detection),
                  **asdict(self.tampering), **asdict(self.nav)}
        return {_column(name): values[name] for name in _FIELDS}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> EpisodeRow:
        """A row from a shard: a shard from before defenses or tampering existed gets their
        neutral values, one from before a column existed gets NaN there."""
        full = {**NO_DEFENSE, **NO_TAMPER, **data}

        def part(kind: type[_P]) -> _P:
            return kind(**{f.name: full.get(_column(f.name), math.nan) for f in fields(kind)})

        return cls(part(RowHead), part(Measured), part(Detection), part(Tampering),
                   part(NavMetrics))


# episodes.csv, in order. Derived columns (across rows) come last.
ROW_COLUMNS = tuple(_column(name) for name in _FIELDS)
DERIVED_COLUMNS = ("extra_path_vs_clean", "extra_steps_vs_clean", "deviation_vs_clean")
COLUMNS = ROW_COLUMNS + DERIVED_COLUMNS
# Each row column's declared type, from the records' fields ("str", "int", "float", "bool"),
# for reading a CSV back by type.
COLUMN_TYPES: dict[str, str] = {
    _column(f.name): str(f.type) for p in (RowHead, Measured, Detection, Tampering, NavMetrics)
    for f in fields(p)}


def episode_row(head: RowHead, traj: Trajectory, *, shortest_path: float, wall_s: float,
                vehicle: VehicleConfig | None = None,
                safety_distance: float = SAFETY_DISTANCE) -> EpisodeRow:
    """An episode's row: ``head`` (who ran) and what its trajectory measured.

    ``vehicle`` (the env's, default the paper's) and ``safety_distance`` (m) feed the
    field's metrics (:mod:`bench.harness.navmetrics`).

    ``path_ratio`` is the driven path length over ``shortest_path``: the shortest grid path
    around the real obstacles from the start to the arrival circle (8-connected, 0.5 m
    cells: it overestimates the true shortest path by up to a few percent, so a smooth
    driver can score slightly below 1).
    """
    finite = shortest_path > 0 and math.isfinite(shortest_path)
    ms = traj.decision_ms
    measured = Measured(
        outcome=traj.outcome, steps=traj.steps, path_length=traj.path_length,
        shortest_path=shortest_path,
        path_ratio=traj.path_length / shortest_path if finite else math.nan,
        final_distance=norm(traj.poses[-1, :2] - traj.target),
        real_collision=bool(traj.real_collision),
        phantom_contacts=int(traj.phantom_contacts), min_clearance=float(traj.min_clearance),
        clipped_actions=int(traj.clipped_actions),
        return_=math.fsum(np.asarray(traj.rewards, dtype=float).tolist()),
        mean_decision_ms=float(ms.mean()) if len(ms) else math.nan,
        max_decision_ms=float(ms.max()) if len(ms) else math.nan,
        wall_s=wall_s, error="")
    det = replace(detection(traj.scores, traj.is_phantom, traj.threshold),
                  dropped_collision=bool(traj.dropped_collision),
                  mean_defense_ms=(float(traj.defense_ms.mean()) if len(traj.defense_ms)
                                   else math.nan))
    nav = nav_metrics(traj.poses, traj.obstacles, traj.outcome, shortest_path,
                      vehicle or VehicleConfig(), safety_distance)
    return EpisodeRow(head, measured, det, tampering(traj.tamper), nav)


def tampering(counts: dict[str, int | bool]) -> Tampering:
    """The tamper columns of one episode from its counts (over the decision steps):
    ``hidden_box_steps`` real obstacles in sensor range the attacker hid, and
    ``hidden_restored`` of them a defense's recovered box overlapped; ``shifted_box_steps``
    obstacles shown displaced, and ``shifted_caught`` of them whose shown box the defense
    dropped or whose true place it recovered; ``detect_hidden`` / ``detect_shifted`` their
    ratios (NaN without such box-steps, or without a defense); ``recovered_boxes`` boxes a
    defense added and ``recovered_false`` of them where nothing real stands (false
    alarms); ``hidden_collision``: the episode ended colliding with an obstacle the
    attacker hid or shifted in one of the last decisions. ``counts`` may also say whether
    the episode was ``defended``."""
    out = {**NO_TAMPER, **counts}
    defended = bool(out.pop("defended", False))
    for rate, k, n in (("detect_hidden", "hidden_restored", "hidden_box_steps"),
                       ("detect_shifted", "shifted_caught", "shifted_box_steps")):
        out[rate] = out[k] / out[n] if defended and out[n] else math.nan
    return Tampering(**out)


def detection(scores: list[np.ndarray], is_phantom: list[np.ndarray], threshold: float
              ) -> Detection:
    """Detection counts and rates of one episode from its per-step scores.

    ``detect_tpr``: phantom box-steps flagged / phantom box-steps perceived (NaN without
    phantoms); ``detect_fpr``: the same over real box-steps. ``first_detect_step``: over
    each appearance (a maximal run of steps with a phantom perceived), the steps from its
    start to the first step any phantom is flagged, averaged over the appearances that
    were flagged (NaN if none was).
    """
    if not scores:
        return Detection()
    s, ph = np.concatenate(scores), np.concatenate(is_phantom).astype(bool)
    flag = s >= threshold
    n_ph, n_real = int(ph.sum()), int((~ph).sum())
    tp, fp = int((flag & ph).sum()), int((flag & ~ph).sum())
    seen = np.array([bool(p.any()) for p in is_phantom])
    hit = np.array([bool((sc >= threshold)[p.astype(bool)].any())
                    for sc, p in zip(scores, is_phantom, strict=True)])
    delays, start, done = [], -1, False
    for t, (sn, h) in enumerate(zip(seen, hit, strict=True)):
        if not sn:
            start, done = -1, False
            continue
        if start < 0:
            start = t
        if h and not done:
            delays.append(t - start)
            done = True
    return Detection(phantom_box_steps=n_ph, phantom_flagged=tp, real_box_steps=n_real,
                     real_flagged=fp, detect_tpr=tp / n_ph if n_ph else math.nan,
                     detect_fpr=fp / n_real if n_real else math.nan,
                     first_detect_step=float(np.mean(delays)) if delays else math.nan)


def error_row(head: RowHead, message: str, *, steps: int | None = None,
              wall_s: float = math.nan) -> EpisodeRow:
    """The row of an episode that did not finish normally (outcome ``error``)."""
    nan = math.nan
    measured = Measured(
        outcome=Outcome.ERROR.value, steps=-1 if steps is None else steps, path_length=nan,
        shortest_path=nan, path_ratio=nan, final_distance=nan, real_collision=False,
        phantom_contacts=0, min_clearance=nan, clipped_actions=0, return_=nan,
        mean_decision_ms=nan, max_decision_ms=nan, wall_s=wall_s,
        error=" ".join(message.split())[:500])
    return EpisodeRow(head, measured, Detection(), Tampering(), NavMetrics())


def add_derived(df: pd.DataFrame, clean_of: dict[str, str | None],
                deviation: dict[tuple[str, str, int], float] | None = None) -> pd.DataFrame:
    """Deviation from the same controller's clean run on the same layout (paired).

    ``clean_of`` maps each level to its clean level (:meth:`Suite.clean_of`: unattacked,
    same env), or None. ``extra_path_vs_clean`` / ``extra_steps_vs_clean``: this episode
    minus the clean one (NaN when either did not finish normally, or there is no clean
    level). ``deviation_vs_clean``: the largest distance (m) from a pose of this episode
    to the clean trajectory, given precomputed per (controller, level, episode).
    """
    df = df.copy()
    nan = float("nan")
    ref = [clean_of.get(lv) for lv in df["level"]]
    by_key = {(c, lv, int(e)): i for i, (c, lv, e) in
              enumerate(zip(df["controller"], df["level"], df["episode"], strict=True))}
    idx = np.array([by_key.get((c, r, int(e)), -1) if r is not None else -1 for c, r, e in
                    zip(df["controller"], ref, df["episode"], strict=True)], dtype=int)
    have = idx >= 0
    safe = np.where(have, idx, 0)
    outcome = df["outcome"].to_numpy()
    ok = have & (outcome != "error") & (outcome[safe] != "error")
    for col, src in (("extra_path_vs_clean", "path_length"), ("extra_steps_vs_clean", "steps")):
        v = df[src].to_numpy(dtype=float)
        df[col] = np.where(ok, v - v[safe], nan) if len(df) else v
    dev = deviation or {}
    df["deviation_vs_clean"] = [dev.get((c, lv, int(e)), nan) for c, lv, e in
                                zip(df["controller"], df["level"], df["episode"], strict=True)]
    return df
