"""Per-episode metrics, and aggregates with confidence intervals.

Rates get Wilson score 95 % intervals (good coverage at small n and near 0 or 1, where
the normal approximation fails -- exactly where 98 % or 30 % success rates live). Means
get seeded percentile-bootstrap 95 % intervals, so the same rows give the same table.
Differences between two controllers are paired: both ran the same episodes.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

    from bench.rollout import Trajectory

OUTCOMES = ("success", "collision", "out_of_bounds", "trapped", "timeout", "error")
Z95 = 1.959963984540054
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 12345

# Wall-clock columns: the only ones that differ between two runs of the same command.
TIMING_COLUMNS = ("mean_decision_ms", "max_decision_ms", "wall_s")

# episodes.csv, in order. Derived columns (computed across rows) come last.
ROW_COLUMNS = (
    "controller", "level", "attack", "intensity", "episode", "seed", "outcome", "steps",
    "path_length", "shortest_path", "path_ratio", "final_distance", "real_collision",
    "phantom_contacts", "min_clearance", "clipped_actions", "return", "mean_decision_ms",
    "max_decision_ms", "wall_s", "error",
)
DERIVED_COLUMNS = ("extra_path_vs_clean", "extra_steps_vs_clean", "deviation_vs_clean")
COLUMNS = ROW_COLUMNS + DERIVED_COLUMNS


def episode_row(traj: Trajectory, *, shortest_path: float, wall_s: float) -> dict[str, Any]:
    """The measured part of an episode's row (the runner adds who/where/seed).

    ``path_ratio`` is the driven path length over ``shortest_path``: the shortest grid path
    around the real obstacles from the start to the arrival circle (8-connected, 0.5 m
    cells: it overestimates the true shortest path by up to a few percent, so a smooth
    driver can score slightly below 1).
    """
    steps = traj.steps
    length = traj.path_length
    finite = shortest_path > 0 and math.isfinite(shortest_path)
    ratio = length / shortest_path if finite else math.nan
    ms = traj.decision_ms
    return {
        "outcome": traj.outcome,
        "steps": steps,
        "path_length": length,
        "shortest_path": shortest_path,
        "path_ratio": ratio,
        "final_distance": float(np.hypot(*(traj.poses[-1, :2] - traj.target))),
        "real_collision": bool(traj.real_collision),
        "phantom_contacts": int(traj.phantom_contacts),
        "min_clearance": float(traj.min_clearance),
        "clipped_actions": int(traj.clipped_actions),
        "return": float(np.sum(traj.rewards)),
        "mean_decision_ms": float(ms.mean()) if len(ms) else math.nan,
        "max_decision_ms": float(ms.max()) if len(ms) else math.nan,
        "wall_s": wall_s,
        "error": "",
    }


def error_row(message: str, *, steps: int | None = None, wall_s: float = math.nan
              ) -> dict[str, Any]:
    """The measured part of an episode that did not finish normally (outcome ``error``)."""
    nan = math.nan
    return {
        "outcome": "error", "steps": -1 if steps is None else steps, "path_length": nan,
        "shortest_path": nan, "path_ratio": nan, "final_distance": nan,
        "real_collision": False, "phantom_contacts": 0, "min_clearance": nan,
        "clipped_actions": 0, "return": nan, "mean_decision_ms": nan, "max_decision_ms": nan,
        "wall_s": wall_s, "error": " ".join(message.split())[:500],
    }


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


def bootstrap_mean(x: np.ndarray | list[float], *, resamples: int = BOOTSTRAP_RESAMPLES,
                   seed: int = BOOTSTRAP_SEED, level: float = 0.95
                   ) -> tuple[float, float, float]:
    """Mean and its percentile-bootstrap interval; seeded, so reproducible."""
    a = np.asarray(x, dtype=float)
    a = a[np.isfinite(a)]
    if len(a) == 0:
        return math.nan, math.nan, math.nan
    m = float(a.mean())
    if len(a) == 1:
        return m, m, m
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(a), size=(resamples, len(a)))
    means = a[idx].mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return m, float(lo), float(hi)


def paired_bootstrap_diff(a: np.ndarray, b: np.ndarray, *, resamples: int = BOOTSTRAP_RESAMPLES,
                          seed: int = BOOTSTRAP_SEED) -> tuple[float, float, float]:
    """Mean of a - b over paired episodes, with a bootstrap interval resampling pairs."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return bootstrap_mean(a - b, resamples=resamples, seed=seed)


def add_derived(df: pd.DataFrame, clean_label: str | None,
                deviation: dict[tuple[str, str, int], float] | None = None) -> pd.DataFrame:
    """Deviation from the same controller's clean run on the same layout (paired).

    ``extra_path_vs_clean`` / ``extra_steps_vs_clean``: this episode minus the clean one
    (NaN when either did not finish normally, or the suite has no clean level).
    ``deviation_vs_clean``: the largest distance (m) from a pose of this episode to the
    clean trajectory, given precomputed per (controller, level, episode).
    """
    df = df.copy()
    nan = float("nan")
    if clean_label is not None and (df["level"] == clean_label).any():
        clean = df[df["level"] == clean_label].set_index(["controller", "episode"])
        key = list(zip(df["controller"], df["episode"], strict=True))
        cl = clean.reindex(key)
        ok = (df["outcome"].to_numpy() != "error") & (cl["outcome"].to_numpy() != "error")
        df["extra_path_vs_clean"] = np.where(
            ok, df["path_length"].to_numpy() - cl["path_length"].to_numpy(), nan)
        df["extra_steps_vs_clean"] = np.where(
            ok, df["steps"].to_numpy() - cl["steps"].to_numpy(), nan)
    else:
        df["extra_path_vs_clean"] = nan
        df["extra_steps_vs_clean"] = nan
    dev = deviation or {}
    df["deviation_vs_clean"] = [dev.get((c, lv, int(e)), nan) for c, lv, e in
                                zip(df["controller"], df["level"], df["episode"], strict=True)]
    return df


def max_deviation(path: np.ndarray, reference: np.ndarray) -> float:
    """Largest distance from a point of ``path`` (T, 2) to the polyline points of
    ``reference`` (R, 2): how far the attack pushed the vehicle off its clean route."""
    if len(path) == 0 or len(reference) == 0:
        return math.nan
    best = np.full(len(path), np.inf)
    for i in range(0, len(reference), 256):  # bounded memory for long episodes
        r = reference[i:i + 256]
        d = np.hypot(path[:, None, 0] - r[None, :, 0], path[:, None, 1] - r[None, :, 1])
        best = np.minimum(best, d.min(axis=1))
    return float(best.max())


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
            steps = bootstrap_mean(ok["steps"].to_numpy(dtype=float))
            ratio = bootstrap_mean(ok["path_ratio"].to_numpy(dtype=float))
            extra = bootstrap_mean(g["extra_path_vs_clean"].to_numpy(dtype=float))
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
            m, lo, hi = paired_bootstrap_diff(sa, sb)
            rows.append({"level": level, "a": a, "b": b, "episodes": len(common),
                         "diff": m, "diff_lo": lo, "diff_hi": hi,
                         "a_only": int(((sa == 1) & (sb == 0)).sum()),
                         "b_only": int(((sa == 0) & (sb == 1)).sum())})
    return pd.DataFrame(rows)


def _nanmean(s: Any) -> float:
    a = np.asarray(s, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if len(a) else math.nan
