"""Robustness over training seeds, for controllers made of several trained agents.

A controller whose class has the hook ``training_seed_names(**params)`` runs episode
``s`` (its env seed) with agent ``names[s % len(names)]`` (the shipped ``ddpg`` and
``eddpg`` do), so one suite run holds every agent's own success rates. Per controller:
each agent's success per level, its worst attacked level, and across agents the
interquartile mean (IQM, ``scipy.stats.trim_mean(x, 0.25)``) with a stratified-bootstrap
95 % interval (episodes resampled within each agent, seeded) and the median agent (the
one whose mean success over the levels is the median). With 3 agents the IQM is their
mean: 3 is far too few for a claim about the recipe, which is what this section shows.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from bench.analysis.bootstrap import stratified_iqm_ci
from bench.harness.controllers import resolve_installed, training_seed_names
from bench.harness.suite import ControllerEntry

if TYPE_CHECKING:
    import pandas as pd



def agent_names(controllers: Sequence[ControllerEntry]) -> dict[str, list[str]]:
    """Controller name -> its agents' names, from each class's optional hook."""
    out: dict[str, list[str]] = {}
    for c in controllers:
        cls = resolve_installed(c.spec)
        names = (training_seed_names(cls, c.params) or []) if cls is not None else []
        if len(names) > 1:
            out[c.name] = list(names)
    return out


def robustness_md(df: pd.DataFrame, controllers: Sequence[ControllerEntry], levels: list[str],
                  attacked: list[str]) -> str:
    """The table1.md section: one table per multi-agent controller (empty string if none)."""
    blocks = []
    for ctrl, names in agent_names(controllers).items():
        g = df[(df["controller"] == ctrl) & df["level"].isin(levels)]
        if g.empty:
            continue
        agent = np.array([names[int(s) % len(names)] for s in g["seed"]])
        ok = (g["outcome"] == "success").to_numpy()
        lv = g["level"].to_numpy()
        head = ["agent", *levels, "worst attacked level", "mean"]
        names = [n for n in names if (agent == n).any()]  # a short run may skip some
        rows, means = [], []
        for n in names:
            rate = {x: ok[(agent == n) & (lv == x)].mean() for x in levels
                    if ((agent == n) & (lv == x)).any()}
            worst = min((x for x in attacked if x in rate), key=lambda x: rate[x], default=None)
            mean = float(np.mean(list(rate.values())))
            means.append(mean)
            rows.append([n, *[f"{100 * rate[x]:.0f}" if x in rate else "–" for x in levels],
                         f"{worst} {100 * rate[worst]:.0f}" if worst else "–", f"{100 * mean:.0f}"])
        cells = []
        for x in levels:
            per = [a for a in (ok[(agent == n) & (lv == x)] for n in names) if len(a)]
            m, a, b = stratified_iqm_ci(per) if per else (np.nan, np.nan, np.nan)
            cells.append(f"{100 * m:.0f} [{100 * a:.0f}, {100 * b:.0f}]" if per else "–")
        rows.append(["IQM [95 % CI]", *cells, "", ""])
        median = names[int(np.argsort(means)[len(means) // 2])]
        blocks.append(f"### `{ctrl}`: {len(names)} agents; median agent `{median}`\n\n"
                      + "| " + " | ".join(head) + " |\n|" + "---|" * len(head) + "\n"
                      + "\n".join("| " + " | ".join(r) + " |" for r in rows))
    if not blocks:
        return ""
    return ("## Robustness over training seeds\n\nSuccess % of each trained agent (episode "
            "`s` runs agent `s mod n`), its worst attacked level, and the IQM over agents "
            "with a stratified-bootstrap 95 % interval (episodes resampled within each agent: "
            "it measures the episodes' noise, not how a new training seed would do)."
            "\n\n" + "\n\n".join(blocks) + "\n")
