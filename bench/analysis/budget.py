"""Attack-budget axes: success against one attack parameter at a time.

A level's ``intensity`` is one number that may mix phantom count and distance; its attack
parameters are not. For each attack kind, every numeric budget parameter (``AXES``) that
varies between levels whose other parameters (and env) are all equal becomes a series:
success against that axis, with everything else held. ``n_phantoms`` series also start
at the paired clean level (0 phantoms). The tidy table is ``budget.csv``; the figure,
one panel per (attack, axis), ``figures/budget.png``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import pandas as pd

from bench.env.attacks import make_attack
from bench.errors import BenchError
from bench.harness.suite import Level, Suite

AXES = ("n_phantoms", "lookahead", "lead", "size", "p_active")
COLUMNS = ("attack", "axis", "value", "level", "controller", "episodes", "success_rate",
           "success_lo", "success_hi")


def level_params(level: Level) -> dict[str, Any] | None:
    """Every parameter of a suite level's attack, defaults filled in; None for the clean
    level, or an attack this installation cannot build (a plugin not installed)."""
    if level.attack == "none":
        return None
    try:
        atk = make_attack(level.attack, **level.params)
    except (BenchError, ValueError, TypeError):
        return None
    return atk.params() if atk is not None else None


def series(levels: Sequence[Level]) -> list[tuple[str, str, list[tuple[str, float]]]]:
    """(attack, axis, [(level label, axis value), ...] sorted by value) for every axis
    that varies with all else equal; the largest such group per (attack, axis)."""
    full = [(lv, level_params(lv)) for lv in levels]
    out = []
    for kind in dict.fromkeys(lv.attack for lv, p in full if p is not None):
        of_kind = [(lv, p) for lv, p in full if p is not None and lv.attack == kind]
        for axis in AXES:
            groups: dict[str, list[tuple[str, float]]] = {}
            for lv, p in of_kind:
                if axis not in p or not isinstance(p[axis], int | float):
                    continue
                rest = {k: v for k, v in p.items() if k != axis}
                key = json.dumps([rest, lv.env], sort_keys=True, default=str)
                groups.setdefault(key, []).append((lv.label, float(p[axis])))
            best = max(groups.values(), key=lambda g: len({v for _, v in g}), default=[])
            if len({v for _, v in best}) < 2:
                continue
            if axis == "n_phantoms":
                env = next(lv.env for lv, _ in of_kind if lv.label == best[0][0])
                clean = next((lv.label for lv in levels if lv.attack == "none"
                              and lv.env == env), None)
                if clean is not None:
                    best = [(clean, 0.0), *best]
            out.append((kind, axis, sorted(best, key=lambda lv_v: lv_v[1])))
    return out


def budget_table(summary: pd.DataFrame, suite: Suite | None) -> pd.DataFrame:
    """One row per (attack, axis, value, controller): the success rate and its interval."""
    levels = suite.levels if suite is not None else ()
    by = summary.set_index(["controller", "level"])
    rows = []
    for kind, axis, points in series(levels):
        for c in dict.fromkeys(summary["controller"]):
            for label, value in points:
                if (c, label) not in by.index:
                    continue
                r = by.loc[(c, label)]
                rows.append({"attack": kind, "axis": axis, "value": value, "level": label,
                             "controller": c, "episodes": int(r["episodes"]),
                             "success_rate": r["success_rate"], "success_lo": r["success_lo"],
                             "success_hi": r["success_hi"]})
    return pd.DataFrame(rows, columns=list(COLUMNS))
