"""Per-controller decision latency, for ``bench perf --json`` (key ``controller_ms_per_step``).

Each controller runs the same seeded episodes under the paper's attack (``onpath`` by
default: replanning controllers pay most there, since the phantom keeps invalidating
their path). The figure per step is the wall time of ``act()`` as the rollout records it,
so a replan is charged to the step that triggered it. Controllers that plan (``rrtstar``,
``oracle``) also report the time per (re)plan and plans per episode from their
``stats`` (:class:`planners.rrtstar.PlanStats`).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

import bench  # noqa: F401  (registers bench/AOINav-v0)
from bench.controllers import make_controller
from bench.errors import BenchError, UnknownNameError
from bench.rollout import rollout


def _summary(ms: list[float]) -> dict[str, float]:
    a = np.asarray(ms, dtype=float)
    if a.size == 0:
        return {"median_ms": float("nan"), "p95_ms": float("nan"), "mean_ms": float("nan")}
    return {"median_ms": float(np.median(a)), "p95_ms": float(np.percentile(a, 95)),
            "mean_ms": float(a.mean())}


def controller_latency(names: list[str], episodes: int, seed: int, *,
                       attack: str | None = "onpath",
                       attack_params: dict[str, Any] | None = None) -> dict[str, Any]:
    """Decision time per step (median, p95, mean; ms) of each named controller.

    Episodes use seeds ``seed .. seed + episodes - 1``, the same for every controller.
    A controller that cannot be built (e.g. a missing checkpoint) gets ``{"error": ...}``
    instead of stopping the whole measurement; an unknown name still raises.
    """
    env = gym.make("bench/AOINav-v0", attack=attack, attack_params=attack_params or {})
    out: dict[str, Any] = {}
    for name in names:
        try:
            ctrl = make_controller(name)
        except UnknownNameError:
            raise
        except BenchError as e:
            out[name] = {"error": str(e)}
            continue
        steps: list[float] = []
        plan_ms: list[float] = []
        plans: list[int] = []
        outcomes: dict[str, int] = {}
        for k in range(episodes):
            tr = rollout(env, ctrl, seed=seed + k)
            steps.extend(tr.decision_ms.tolist())
            outcomes[tr.outcome] = outcomes.get(tr.outcome, 0) + 1
            stats = getattr(ctrl, "stats", None)
            if stats is not None and hasattr(stats, "plan_ms"):
                plan_ms.extend(stats.plan_ms)
                plans.append(stats.plans)
        row: dict[str, Any] = {**_summary(steps), "steps": len(steps), "episodes": episodes,
                               "attack": attack, "outcomes": outcomes}
        if plans:
            per_plan = _summary(plan_ms)
            row["plan_ms"] = {k.replace("_ms", ""): v for k, v in per_plan.items()}
            row["plans_per_episode"] = float(np.mean(plans))
        out[name] = row
    env.close()
    return out
