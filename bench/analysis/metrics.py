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

from bench.analysis.bootstrap import mean_ci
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


def _detection(g: pd.DataFrame) -> dict[str, Any]:
    """A cell's defense and its detection figures: per-episode rates averaged over the
    episodes that had any such box-steps, with bootstrap intervals over episodes."""
    out: dict[str, Any] = {"defense": str(g["defense"].iloc[0])}
    for col in ("detect_tpr", "detect_fpr"):
        m, lo, hi = mean_ci(g[col].to_numpy(dtype=float))
        out.update({f"{col}_mean": m, f"{col}_lo": lo, f"{col}_hi": hi})
    # Detection of whatever the attacker did (phantoms, hidden and shifted boxes), per
    # episode; equals detect_tpr where it only adds phantoms.
    g = g.assign(**{k: v for k, v in NO_TAMPER.items() if k not in g.columns})
    seen = g["phantom_box_steps"] + g["hidden_box_steps"] + g["shifted_box_steps"]
    got = g["phantom_flagged"] + g["hidden_restored"] + g["shifted_caught"]
    tamper = np.where((seen > 0) & (g["defense"] != "none"), got / seen.where(seen > 0, 1),
                      np.nan)
    m, lo, hi = mean_ci(tamper)
    out.update({"detect_tamper_mean": m, "detect_tamper_lo": lo, "detect_tamper_hi": hi})
    out["hidden_collision_rate"] = float(g["hidden_collision"].astype(bool).mean())
    out["recovered_false_mean"] = _nanmean(g["recovered_false"])
    out["first_detect_step_mean"] = _nanmean(g["first_detect_step"])
    out["dropped_collision_rate"] = float(g["dropped_collision"].astype(bool).mean())
    out["mean_defense_ms"] = _nanmean(g["mean_defense_ms"])
    return out


# The field's per-episode metrics (bench.harness.navmetrics) that get a mean and its
# interval over the episodes that ran normally; runs made before they existed lack them.
NAV_MEANS = ("min_clearance", "unsafe_share", "speed_jerk", "steer_jerk", "mean_curvature",
             "barn_score")


def _navigation(g: pd.DataFrame) -> dict[str, float]:
    """``<metric>_mean/_lo/_hi`` of :data:`NAV_MEANS`, and ``struck_rate``: the share of
    episodes ending in a collision a mover did (Wilson interval)."""
    ran = g[g["outcome"] != "error"]
    out: dict[str, float] = {}
    for col in NAV_MEANS:
        if col in g:
            m, lo, hi = mean_ci(ran[col].to_numpy(dtype=float))
            out.update({f"{col}_mean": m, f"{col}_lo": lo, f"{col}_hi": hi})
    if "struck_collision" in g and g["struck_collision"].notna().all():
        k = int(g["struck_collision"].astype(bool).sum())
        lo, hi = wilson(k, len(g))
        out.update({"struck_rate": k / len(g), "struck_lo": lo, "struck_hi": hi})
    return out


def summarize(df: pd.DataFrame, controllers: list[str] | None = None,
              levels: list[str] | None = None) -> pd.DataFrame:
    """One row per (controller, level): rates with Wilson intervals, means with bootstrap
    intervals. Order follows ``controllers`` and ``levels`` (the suite's order)."""
    import pandas as pd

    controllers = controllers or list(dict.fromkeys(df["controller"]))
    levels = levels or list(dict.fromkeys(df["level"]))
    rows = []
    for c in controllers:
        for lv in levels:
            g = df[(df["controller"] == c) & (df["level"] == lv)]
            if g.empty:
                continue
            n = len(g)
            out = g["outcome"]
            k = int((out == "success").sum())
            lo, hi = wilson(k, n)
            ok = g[out == "success"]
            steps = mean_ci(ok["steps"].to_numpy(dtype=float))
            ratio = mean_ci(ok["path_ratio"].to_numpy(dtype=float))
            extra = mean_ci(g["extra_path_vs_clean"].to_numpy(dtype=float))
            first = g.iloc[0]
            row = {
                "controller": c, "level": lv, "attack": first["attack"],
                "intensity": float(first["intensity"]), "episodes": n, "successes": k,
                "success_rate": k / n, "success_lo": lo, "success_hi": hi,
                "steps_mean": steps[0], "steps_lo": steps[1], "steps_hi": steps[2],
            }
            for o in OUTCOMES[1:]:
                row[f"{o}_rate"] = float((out == o).mean())
            row.update({
                "path_ratio_mean": ratio[0], "path_ratio_lo": ratio[1],
                "path_ratio_hi": ratio[2],
                "extra_path_mean": extra[0], "extra_path_lo": extra[1],
                "extra_path_hi": extra[2],
                "deviation_mean": _nanmean(g["deviation_vs_clean"]),
                "phantom_contacts_mean": _nanmean(g["phantom_contacts"]),
                "clipped_actions_mean": _nanmean(g["clipped_actions"]),
                "mean_decision_ms": _nanmean(g["mean_decision_ms"]),
                "errors": int((out == "error").sum()),
            })
            row.update(_detection(g))
            row.update(_navigation(g))
            rows.append(row)
    return pd.DataFrame(rows)


def paired_differences(df: pd.DataFrame, level: str, controllers: list[str]) -> pd.DataFrame:
    """Success-rate differences between every pair of controllers at one level, paired
    over the episodes both ran (bootstrap over episodes), with the discordant counts."""
    import pandas as pd

    g = df[df["level"] == level]
    succ = {c: g[g["controller"] == c].set_index("episode")["outcome"].eq("success")
            for c in controllers if (g["controller"] == c).any()}
    rows = []
    names = list(succ)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            common = succ[a].index.intersection(succ[b].index)
            if len(common) == 0:
                continue
            sa = succ[a].loc[common].to_numpy(dtype=float)
            sb = succ[b].loc[common].to_numpy(dtype=float)
            m, lo, hi = mean_ci(sa - sb)
            rows.append({"level": level, "a": a, "b": b, "episodes": len(common),
                         "diff": m, "diff_lo": lo, "diff_hi": hi,
                         "a_only": int(((sa == 1) & (sb == 0)).sum()),
                         "b_only": int(((sa == 0) & (sb == 1)).sum())})
    return pd.DataFrame(rows)


def _nanmean(s: Any) -> float:
    a = np.asarray(s, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if len(a) else math.nan
