"""Aggregates of episode rows, with confidence intervals.

Rates get Wilson score 95 % intervals (good coverage at small n and near 0 or 1, where
the normal approximation fails -- exactly where 98 % or 30 % success rates live). Means
get seeded percentile-bootstrap 95 % intervals (:mod:`bench.analysis.bootstrap`, the one
bootstrap of every table), so the same rows give the same table.
Differences between two controllers are paired: both ran the same episodes.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from bench.analysis.bootstrap import Interval, mean_cis
from bench.harness.rows import NO_TAMPER, OUTCOMES

if TYPE_CHECKING:
    import pandas as pd
Z95 = 1.959963984540054

def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for k successes in n trials; (nan, nan) when n == 0."""
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo = 0.0 if k == 0 else max(0.0, centre - half)  # exact ends, no rounding residue
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


Intervals = dict[str, Interval]  # a cell's bootstrap intervals, by column stem


def _tamper_share(g: pd.DataFrame) -> np.ndarray:
    """Per episode, the share of whatever the attacker did (phantoms, hidden and shifted
    boxes) that the defense caught; equals detect_tpr where it only adds phantoms."""
    seen = g["phantom_box_steps"] + g["hidden_box_steps"] + g["shifted_box_steps"]
    got = g["phantom_flagged"] + g["hidden_restored"] + g["shifted_caught"]
    return np.where((seen > 0) & (g["defense"] != "none"), got / seen.where(seen > 0, 1),
                    np.nan)


# The field's per-episode metrics (bench.harness.navmetrics) that get a mean and its
# interval over the episodes that ran normally; runs made before they existed lack them.
NAV_MEANS = ("min_clearance", "unsafe_share", "speed_jerk", "steer_jerk", "mean_curvature",
             "barn_score")


def _interval_samples(g: pd.DataFrame) -> dict[str, np.ndarray]:
    """The per-episode values behind each of a cell's bootstrap intervals, by the stem of
    their ``<stem>_mean/_lo/_hi`` columns."""
    ok = g[g["outcome"] == "success"]
    ran = g[g["outcome"] != "error"]
    out = {"steps": ok["steps"].to_numpy(dtype=float),
           "path_ratio": ok["path_ratio"].to_numpy(dtype=float),
           "extra_path": g["extra_path_vs_clean"].to_numpy(dtype=float),
           "detect_tpr": g["detect_tpr"].to_numpy(dtype=float),
           "detect_fpr": g["detect_fpr"].to_numpy(dtype=float),
           "detect_tamper": _tamper_share(g)}
    out.update({col: ran[col].to_numpy(dtype=float) for col in NAV_MEANS if col in g})
    return out


def _ci_columns(ci: Intervals, stem: str) -> dict[str, float]:
    m, lo, hi = ci[stem]
    return {f"{stem}_mean": m, f"{stem}_lo": lo, f"{stem}_hi": hi}


def _detection(g: pd.DataFrame, ci: Intervals) -> dict[str, Any]:
    """A cell's defense and its detection figures: per-episode rates averaged over the
    episodes that had any such box-steps, with bootstrap intervals over episodes."""
    out: dict[str, Any] = {"defense": str(g["defense"].iloc[0])}
    for stem in ("detect_tpr", "detect_fpr", "detect_tamper"):
        out.update(_ci_columns(ci, stem))
    out["hidden_collision_rate"] = float(g["hidden_collision"].astype(bool).mean())
    out["recovered_false_mean"] = _nanmean(g["recovered_false"])
    out["first_detect_step_mean"] = _nanmean(g["first_detect_step"])
    out["dropped_collision_rate"] = float(g["dropped_collision"].astype(bool).mean())
    out["mean_defense_ms"] = _nanmean(g["mean_defense_ms"])
    return out


def _navigation(g: pd.DataFrame, ci: Intervals) -> dict[str, float]:
    """``<metric>_mean/_lo/_hi`` of :data:`NAV_MEANS`, and ``struck_rate``: the share of
    episodes ending in a collision a mover did (Wilson interval)."""
    out: dict[str, float] = {}
    for col in NAV_MEANS:
        if col in ci:
            out.update(_ci_columns(ci, col))
    if "struck_collision" in g and g["struck_collision"].notna().all():
        k = int(g["struck_collision"].astype(bool).sum())
        lo, hi = wilson(k, len(g))
        out.update({"struck_rate": k / len(g), "struck_lo": lo, "struck_hi": hi})
    return out


def _cell_intervals(cells: list[pd.DataFrame]) -> list[Intervals]:
    """Every cell's bootstrap intervals, each column's over all cells in one batch."""
    samples = [_interval_samples(g) for g in cells]
    out: list[Intervals] = [{} for _ in cells]
    for stem in dict.fromkeys(k for s in samples for k in s):
        have = [i for i, s in enumerate(samples) if stem in s]
        for i, ci in zip(have, mean_cis([samples[i][stem] for i in have]), strict=True):
            out[i][stem] = ci
    return out


def summarize(df: pd.DataFrame, controllers: list[str] | None = None,
              levels: list[str] | None = None) -> pd.DataFrame:
    """One row per (controller, level): rates with Wilson intervals, means with bootstrap
    intervals. Order follows ``controllers`` and ``levels`` (the suite's order)."""
    import pandas as pd

    controllers = controllers or list(dict.fromkeys(df["controller"]))
    levels = levels or list(dict.fromkeys(df["level"]))
    # rows of runs made before the tampering columns existed: the attacker tampered nothing
    df = df.assign(**{k: v for k, v in NO_TAMPER.items() if k not in df.columns})
    by_cell = dict(iter(df.groupby(["controller", "level"], sort=False)))
    cells = [by_cell[(c, lv)] for c in controllers for lv in levels if (c, lv) in by_cell]
    rows = []
    for g, ci in zip(cells, _cell_intervals(cells), strict=True):
        n = len(g)
        out = g["outcome"]
        k = int((out == "success").sum())
        lo, hi = wilson(k, n)
        first = g.iloc[0]
        row = {
            "controller": first["controller"], "level": first["level"],
            "attack": first["attack"], "intensity": float(first["intensity"]),
            "episodes": n, "successes": k,
            "success_rate": k / n, "success_lo": lo, "success_hi": hi,
            **_ci_columns(ci, "steps"),
        }
        for o in OUTCOMES[1:]:
            row[f"{o}_rate"] = float((out == o).mean())
        row.update({
            **_ci_columns(ci, "path_ratio"), **_ci_columns(ci, "extra_path"),
            "deviation_mean": _nanmean(g["deviation_vs_clean"]),
            "phantom_contacts_mean": _nanmean(g["phantom_contacts"]),
            "clipped_actions_mean": _nanmean(g["clipped_actions"]),
            "mean_decision_ms": _nanmean(g["mean_decision_ms"]),
            "errors": int((out == "error").sum()),
        })
        row.update(_detection(g, ci))
        row.update(_navigation(g, ci))
        rows.append(row)
    return pd.DataFrame(rows)


def paired_differences(df: pd.DataFrame, level: str, controllers: list[str]) -> pd.DataFrame:
    """Success-rate differences between every pair of controllers at one level, paired
    over the episodes both ran (bootstrap over episodes), with the discordant counts."""
    import pandas as pd

    g = df[df["level"] == level]
    succ = {c: g[g["controller"] == c].set_index("episode")["outcome"].eq("success")
            for c in controllers if (g["controller"] == c).any()}
    rows, diffs = [], []
    names = list(succ)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            common = succ[a].index.intersection(succ[b].index)
            if len(common) == 0:
                continue
            sa = succ[a].loc[common].to_numpy(dtype=float)
            sb = succ[b].loc[common].to_numpy(dtype=float)
            diffs.append(sa - sb)
            rows.append({"level": level, "a": a, "b": b, "episodes": len(common),
                         "diff": math.nan, "diff_lo": math.nan, "diff_hi": math.nan,
                         "a_only": int(((sa == 1) & (sb == 0)).sum()),
                         "b_only": int(((sa == 0) & (sb == 1)).sum())})
    for row, (m, lo, hi) in zip(rows, mean_cis(diffs), strict=True):
        row.update({"diff": m, "diff_lo": lo, "diff_hi": hi})
    return pd.DataFrame(rows)


def _nanmean(s: Any) -> float:
    a = np.asarray(s, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if len(a) else math.nan
