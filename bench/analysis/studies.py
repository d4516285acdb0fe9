"""Training studies reported (``bench paper --study NAME``): the ablation and the
train-attack x test-attack matrix.

``bench train --study NAME`` leaves ``<runs>/<study>/study.json`` and one folder of
checkpoints per variant. Here every variant becomes one controller of a suite (its
agent by name, ``checkpoint_dir`` its folder; episode ``s`` runs training seed
``s mod n``, so the same episodes meet every variant), run on the study's levels with
the ``aoi`` suite's seeds; each checkpoint's card adds its validation figures. Out come
one tidy row per (variant, training seed, split, level) in ``<study>.csv``, and
``<study>.md``: across training seeds, the interquartile mean (IQM) with a bootstrap
95 % interval over seeds (``scipy.stats.bootstrap``, percentile) and the probability
that a variant's seed beats the baseline's (rliable's probability of improvement,
with its bootstrap interval). With 3 seeds an interval over seeds is wide: that is the
point of reporting it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from bench.analysis.bootstrap import iqm_ci, poi_ci
from bench.errors import BenchError
from bench.harness.controllers import resolve, training_runs, training_seed_names
from bench.harness.store import read_json
from bench.harness.study_record import Study, Variant

STUDY_FILE = "study.json"
WORST = "worst attacked"  # the column of each seed's lowest success over the attacked levels
COLUMNS = ["study", "variant", "agent", "seed", "split", "level", "episodes", "success",
           "collision", "phantom_contact", "mean_steps", "train_steps", "best_step",
           "train_cpu_s"]


def read_study(folder: Path, name: str) -> Study:
    """``<folder>/<name>/study.json``, the study as trained."""
    path = folder / name / STUDY_FILE
    if not path.exists():
        raise BenchError(f"no {STUDY_FILE} in {path.parent}; train the study first: "
                         f"bench train --study {name} --seeds 0-2")
    return Study.from_json(read_json(path), str(path))


def variant_dir(study: Study, folder: Path, v: str) -> tuple[Path | None, dict[str, Any]]:
    """Where a variant's seed folders are, and the controller parameters that load them: a
    ``shipped`` variant is the agent's shipped checkpoints (found through the controller's
    ``training_runs`` hook), one ``from: STUDY/VARIANT`` that variant's folder under the same
    runs folder, any other the study's own folder."""
    spec = study.variants[v]
    if spec.shipped:
        runs = training_runs(resolve(spec.agent))
        return (runs[0].parent if runs else None), {}
    vdir = (folder / (spec.source or f"{study.study}/{v}")).resolve()
    return vdir, {"checkpoint_dir": str(vdir)}


def seed_folders(study: Study, folder: Path, v: str) -> list[Path]:
    """The variant's trained seed folders in the order its controller loads them (its
    ``training_seed_names`` hook, which lists done seeds only), so episode ``s`` is
    credited to the seed that ran it."""
    vdir, params = variant_dir(study, folder, v)
    agent = study.variants[v].agent
    names = training_seed_names(resolve(agent), params)
    if names is None:
        raise BenchError(f"study {study.study} variant {v}: controller {agent!r} does not "
                         "name its training seeds (training_seed_names)")
    return [] if vdir is None else [vdir / n for n in names]


def unfinished(study: Study, folder: Path, v: str) -> list[Path]:
    """Seed folders of the variant that its controller leaves out (not an agent yet: still
    training, interrupted, or incomplete), to name them."""
    vdir, _ = variant_dir(study, folder, v)
    if vdir is None or study.variants[v].shipped or not vdir.is_dir():
        return []
    loaded = set(seed_folders(study, folder, v))
    return sorted(p for p in vdir.glob("seed*") if p.is_dir() and p not in loaded)


def suite_rows(df: pd.DataFrame, study: Study, folder: Path) -> list[dict[str, Any]]:
    """Per (variant, training seed, level) on the suite's episodes."""
    rows = []
    for v, spec in study.variants.items():
        seeds = seed_folders(study, folder, v)
        g = df[df["controller"] == v]
        if g.empty or not seeds:
            continue
        which = g["seed"].astype(int).to_numpy() % len(seeds)
        for k, sf in enumerate(seeds):
            card = json.loads((sf / "card.json").read_text())
            for lv, e in g[which == k].groupby("level", sort=False):
                ok = e["outcome"] == "success"
                rows.append(_row(study, v, spec, sf, card, "suite", str(lv), len(e), ok.mean(),
                                 (e["outcome"] == "collision").mean(),
                                 e.loc[ok, "steps"].mean() if ok.any() else np.nan,
                                 float((e["phantom_contacts"] > 0).mean())))
    return rows


def validation_rows(study: Study, folder: Path) -> list[dict[str, Any]]:
    """Per (variant, training seed) from its card: the validation of the kept checkpoint."""
    rows = []
    for v, spec in study.variants.items():
        for sf in seed_folders(study, folder, v):
            card = json.loads((sf / "card.json").read_text())
            for key, lv in (("clean", "clean"), ("attack", "paper")):
                val = card.get("validation", {}).get(key)
                if not val:
                    continue
                n = sum(val["outcomes"].values())
                rows.append(_row(study, v, spec, sf, card, "validation", lv, n, val["success"],
                                 val["outcomes"].get("collision", 0) / n, val["mean_steps"]))
    return rows


def _row(study: Study, v: str, spec: Variant, sf: Path, card: dict[str, Any],
         split: str, level: str, n: int, success: float, collision: float,
         steps: float, phantom_contact: float = np.nan) -> dict[str, Any]:
    return {"study": study.study, "variant": v, "agent": spec.agent,
            "seed": int(card.get("seed", -1)), "split": split, "level": level, "episodes": n,
            "success": float(success), "collision": float(collision),
            "phantom_contact": phantom_contact, "mean_steps": steps,
            "train_steps": card.get("steps"), "best_step": card.get("validation", {}).get("step"),
            "train_cpu_s": card.get("cpu_time_s"), "folder": sf.name}


def _pct(t: tuple[float, float, float]) -> str:
    m, lo, hi = t
    return f"{100 * m:.0f}" if np.isnan(lo) else f"{100 * m:.0f} [{100 * lo:.0f}, {100 * hi:.0f}]"


def _prob(t: tuple[float, float, float]) -> str:
    p, lo, hi = t
    return f"{p:.2f}" if np.isnan(lo) else f"{p:.2f} [{lo:.2f}, {hi:.2f}]"


def _metric_table(g: pd.DataFrame, levels: list[str], metric: str) -> list[str]:
    """Rows: variants; columns: levels; cells: IQM [95 % CI] of ``metric`` in %."""
    lines = ["| variant | seeds | " + " | ".join(levels) + " |", "|" + "---|" * (len(levels) + 2)]
    for v, gv in g.groupby("variant", sort=False):
        cells = [_pct(iqm_ci(gv[gv["level"] == lv][metric].to_numpy()))
                 if (gv["level"] == lv).any() else "–" for lv in levels]
        lines.append(f"| {v} | {gv['seed'].nunique()} | " + " | ".join(cells) + " |")
    return lines


def _poi_table(g: pd.DataFrame, levels: list[str], study: Study) -> list[str]:
    """P(a seed of the variant beats a seed of its baseline) on success, per level."""
    lines = ["| variant | vs | " + " | ".join(levels) + " |", "|" + "---|" * (len(levels) + 2)]
    for v, gv in g.groupby("variant", sort=False):
        vs = study.vs(v)
        if v == vs or not (g["variant"] == vs).any():
            continue
        cells = []
        for lv in levels:
            x = gv[gv["level"] == lv]["success"].to_numpy()
            y = g[(g["variant"] == vs) & (g["level"] == lv)]["success"].to_numpy()
            p = poi_ci(x, y) if len(x) and len(y) else None
            cells.append("–" if p is None else _prob(p))
        lines.append(f"| {v} | {vs} | " + " | ".join(cells) + " |")
    return lines


def _cost_table(g: pd.DataFrame) -> list[str]:
    """Rows: variants; what a seed's training cost (its card's CPU time, one core)."""
    lines = ["| variant | seeds | env steps per seed | CPU h per seed (median [min, max]) "
             "| env steps per CPU s |", "|---|---|---|---|---|"]
    per_seed = g.drop_duplicates(["variant", "seed"])
    for v, gv in per_seed.groupby("variant", sort=False):
        cpu = pd.to_numeric(gv["train_cpu_s"], errors="coerce").dropna()
        steps = pd.to_numeric(gv["train_steps"], errors="coerce").dropna()
        if cpu.empty:
            lines.append(f"| {v} | {len(gv)} | {steps.median():,.0f} | – | – |")
            continue
        h = cpu / 3600
        rate = (steps / cpu).median() if len(steps) == len(cpu) else float("nan")
        lines.append(f"| {v} | {len(gv)} | {steps.median():,.0f} | {h.median():.2f} "
                     f"[{h.min():.2f}, {h.max():.2f}] | {rate:,.0f} |")
    return lines


def with_worst(g: pd.DataFrame, attacked: list[str]) -> tuple[pd.DataFrame, list[str]]:
    """Add each seed's worst attacked level as level ``WORST`` (its lowest success over
    ``attacked``), when the split has two or more attacked levels to take it over."""
    a = g[g["level"].isin(attacked)]
    if a["level"].nunique() < 2:
        return g, []
    worst = (a.groupby(["variant", "seed"], sort=False)["success"].min().reset_index()
             .assign(level=WORST, split=g["split"].iloc[0]))
    return pd.concat([g, worst], ignore_index=True), [WORST]


def study_md(table: pd.DataFrame, study: Study, header: str,
             attacked: list[str] | None = None, name: str = "") -> str:
    """Per split, a table per metric (IQM [95 % CI] per variant and level) and one of
    P(improvement) over each variant's baseline (the study's, or its own ``vs``); with
    two or more ``attacked`` levels, success and P(improvement) get a column for each
    seed's worst attacked level (the robust-RL papers' worst case over attacks). Each
    table's heading names the study, so headings stay distinct where studies meet."""
    blocks = [header]
    tag = f"`{name}`, " if name else ""
    for split, g in table.groupby("split", sort=False):
        levels = list(dict.fromkeys(g["level"]))
        gw, extra = with_worst(g, attacked or [])
        metrics = ["success", "collision"] + (["phantom_contact"] if split == "suite" else [])
        for m in metrics:
            blocks.append(f"### {tag}{split} seeds: {m.replace('_', ' ')} %\n\n" + "\n".join(
                _metric_table(gw, levels + extra, m) if m == "success"
                else _metric_table(g, levels, m)))
        blocks.append(f"### {tag}{split} seeds: P(success > baseline)\n\n"
                      + "\n".join(_poi_table(gw, levels + extra, study)))
    if "train_cpu_s" in table:
        blocks.append(f"### {tag}training cost\n\n" + "\n".join(_cost_table(table)))
    return "\n\n".join(blocks) + "\n"
