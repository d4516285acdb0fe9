"""Defense results of a run: ROC curves from the stored per-step scores, the resilience
table (success per controller+defense x level, with detection rates and the clean cost)
and the arms-race figure. Written by ``bench report`` when a run has any defense.

Outputs: ``roc.csv`` (defense, level, threshold, tpr, fpr; pooled over the run's
controllers and episodes), ``resilience.md``, ``damage_detection.csv``,
``figures/roc.png``, ``figures/arms_race.png``, ``figures/damage_detection.png``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bench.harness.store import load_trajectories, task_lookup

if TYPE_CHECKING:
    import pandas as pd

ROC_POINTS = 60  # thresholds per curve (score quantiles), enough for a smooth curve


def has_defenses(df: pd.DataFrame) -> bool:
    return bool((df["defense"].astype(str) != "none").any())


def base_controller(cell: str, defense: str) -> str:
    """``rrtstar+consistency`` -> ``rrtstar``: the same controller without its defense."""
    suffix = f"+{defense}"
    return cell[: -len(suffix)] if defense != "none" and cell.endswith(suffix) else cell


def _scores(out: Path, df: pd.DataFrame) -> dict[tuple[str, str], list[tuple[Any, Any]]] | None:
    """(defense, level) -> [(scores, is_phantom)] of every defended episode; None when
    some of them have no stored trajectory (cells kept from an earlier run's
    ``episodes.csv``), as a curve pooled over part of the cells would be another curve."""
    lookup = task_lookup(out)
    tasks: dict[str, tuple[str, str]] = {}
    for r in df[df["defense"] != "none"].itertuples():
        t = lookup.get((r.controller, r.level, int(r.episode)))
        if t is None:
            return None
        tasks[t] = (str(r.defense), str(r.level))
    found: dict[tuple[str, str], list[tuple[Any, Any]]] = {}
    for t, key in tasks.items():
        for a in load_trajectories(out, t).values():
            if "scores" in a:
                found.setdefault(key, []).append((a["scores"], a["score_phantom"]))
    return found


def roc_table(out: Path, df: pd.DataFrame) -> pd.DataFrame | None:
    """TPR and FPR over the threshold, per defense x level, from the stored scores.
    ``fpr_with_recovery`` also counts the defense's false recoveries (boxes it added
    where nothing real stands; independent of the threshold) as false alarms. None when
    not every defended episode's scores are stored here."""
    import pandas as pd

    scores = _scores(out, df)
    if scores is None:
        return None

    false = (df.groupby(["defense", "level"])["recovered_false"].sum()
             if "recovered_false" in df.columns else pd.Series(dtype=float))
    rows = []
    for (defense, level), parts in scores.items():
        fr = int(false.get((defense, level), 0))
        s = np.concatenate([p[0] for p in parts]).astype(float)
        ph = np.concatenate([p[1] for p in parts]).astype(bool)
        if not len(s):
            continue
        qs = np.unique(np.quantile(s, np.linspace(0, 1, ROC_POINTS)))
        for th in [*qs[::-1], np.nextafter(1.0, 2.0)]:  # the last: nothing flagged
            flag = s >= th
            rows.append({"defense": defense, "level": level, "threshold": float(th),
                         "tpr": float(flag[ph].mean()) if ph.any() else np.nan,
                         "fpr": float(flag[~ph].mean()) if (~ph).any() else np.nan,
                         "fpr_with_recovery": (float((flag[~ph].sum() + fr) / (~ph).sum())
                                               if (~ph).any() else np.nan),
                         "phantom_box_steps": int(ph.sum()),
                         "real_box_steps": int((~ph).sum()), "recovered_false": fr})
    return pd.DataFrame(rows, columns=["defense", "level", "threshold", "tpr", "fpr",
                                       "fpr_with_recovery", "phantom_box_steps",
                                       "real_box_steps", "recovered_false"])


def _pct(x: float) -> str:
    return "–" if not np.isfinite(x) else f"{100 * x:.0f}"


def resilience_md(summary: pd.DataFrame, clean: dict[str, str | None], title: str) -> str:
    """Success (%) per controller+defense x level with TPR/FPR (%), and the clean cost:
    the cell's clean success minus its undefended controller's, in points."""
    levels = list(dict.fromkeys(summary["level"]))
    cells = list(dict.fromkeys(summary["controller"]))
    by = summary.set_index(["controller", "level"])
    attacked = [lv for lv in levels if clean.get(lv) is not None and clean.get(lv) != lv]
    cleans = [lv for lv in levels if clean.get(lv) == lv]  # every clean level, in order
    head = ["Controller + defense", *levels, "worst case (%, level)",
            f"clean cost (points: {' / '.join(cleans) or 'no clean level'})",
            "collisions with dropped boxes (%, all levels)"]
    lines = [f"# Resilience: {title}", "",
             "Each cell: success % [Wilson 95 % CI]; under it, with a defense, the mean "
             "per-episode TPR / FPR %: the attacker's tampering detected (phantom box-steps "
             "flagged, hidden box-steps restored, shifted box-steps caught) / real box-steps "
             "flagged.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in cells:
        row = [c]
        for lv in levels:
            if (c, lv) not in by.index:
                row.append("")
                continue
            r = by.loc[(c, lv)]
            txt = f"{_pct(r.success_rate)} [{_pct(r.success_lo)}, {_pct(r.success_hi)}]"
            if r.defense != "none":
                tpr = r.detect_tamper_mean if "detect_tamper_mean" in by.columns else \
                    r.detect_tpr_mean
                txt += f"<br>{_pct(tpr)} / {_pct(r.detect_fpr_mean)}"
            row.append(txt)
        worst = [(float(by.loc[(c, lv)].success_rate), lv) for lv in attacked
                  if (c, lv) in by.index]
        row.append(f"{_pct(min(worst)[0])} ({min(worst)[1]})" if worst else "–")
        r0 = by.loc[c].iloc[0]
        base = base_controller(c, str(r0.defense))
        gaps = [f"{100 * (by.loc[(c, ref)].success_rate - by.loc[(base, ref)].success_rate):+.0f}"
                if (c, ref) in by.index and (base, ref) in by.index else "–" for ref in cleans]
        row.append(" / ".join(gaps) if base != c and gaps else "–")
        rates = [float(by.loc[(c, lv)].dropped_collision_rate) for lv in levels
                 if (c, lv) in by.index and "dropped_collision_rate" in by.columns]
        row.append(_pct(float(np.mean(rates))) if rates and r0.defense != "none" else "–")
        lines.append("| " + " | ".join(row) + " |")
    lines += ["", "Worst case: the cell's lowest success over the attacked levels, and "
              "where. Clean cost: the cell's success on each clean level minus the same "
              "controller's without a defense (false alarms drop real obstacles). Collisions "
              "with dropped boxes: episodes ending in a collision with a real obstacle the "
              "defense had dropped in one of its last 4 decisions, averaged over levels; per "
              "level below.", ""]
    lines += _dropped_table(by, cells, levels)
    return "\n".join(lines)


def _dropped_table(by: pd.DataFrame, cells: list[str], levels: list[str]) -> list[str]:
    """Collisions with dropped boxes (% of episodes), per defended cell and level."""
    if "dropped_collision_rate" not in by.columns:
        return []
    rows = [c for c in cells if str(by.loc[c].iloc[0].defense) != "none"]
    if not rows:
        return []
    out = ["## Collisions with dropped boxes (% of episodes)", "",
           "| Controller + defense | " + " | ".join(levels) + " |",
           "|" + "---|" * (len(levels) + 1)]
    for c in rows:
        out.append("| " + " | ".join([c, *[_pct(float(by.loc[(c, lv)].dropped_collision_rate))
                                          if (c, lv) in by.index else "" for lv in levels]])
                   + " |")
    return [*out, ""]


def damage_detection(df: pd.DataFrame, clean: dict[str, str | None],
                     privileged: list[str] | tuple[str, ...] = ()) -> pd.DataFrame:
    """Per defense x attacked level: the success it loses against its clean level
    (points, mean over the defense's cells, privileged ones left out) beside how much of
    the attacker's tampering it detected (phantom box-steps flagged, hidden box-steps
    restored and shifted box-steps caught, pooled over episodes) and its false alarms (real
    box-steps flagged). ``none`` detects nothing: its points show the raw damage."""
    import pandas as pd

    d = df[~df["controller"].isin(list(privileged))]
    rate = d.assign(ok=d["outcome"].eq("success")).groupby(["controller", "level"])["ok"].mean()
    rows = []
    for (defense, level), g in d.groupby(["defense", "level"], sort=False):
        ref = clean.get(str(level))
        if ref is None or ref == level:
            continue
        cells = list(dict.fromkeys(g["controller"]))
        lost = [rate[(c, ref)] - rate[(c, level)] for c in cells if (c, ref) in rate.index]
        seen = int(g[["phantom_box_steps", "hidden_box_steps", "shifted_box_steps"]].sum().sum())
        got = int(g[["phantom_flagged", "hidden_restored", "shifted_caught"]].sum().sum())
        real = int(g["real_box_steps"].sum())
        rows.append({"defense": str(defense), "level": str(level),
                     "attack": str(g["attack"].iloc[0]), "cells": len(cells),
                     "success_lost": 100 * float(np.mean(lost)) if lost else np.nan,
                     "tampered_box_steps": seen,
                     "detection": got / seen if seen and defense != "none" else np.nan,
                     "false_alarm": (int(g["real_flagged"].sum()) / real
                                     if real and defense != "none" else np.nan)})
    return pd.DataFrame(rows, columns=["defense", "level", "attack", "cells", "success_lost",
                                       "tampered_box_steps", "detection", "false_alarm"])
