"""Speed of the env and the controllers (``bench perf``).

Every figure is measured in the same process run, so ratios between them are meaningful;
absolute numbers depend on the machine (reported in the JSON's ``host``). Controller
latency: each controller runs the same seeded episodes under the paper's attack
(``onpath`` by default: replanning controllers pay most there, since the phantom keeps
invalidating their path); the figure per step is the wall time of ``act()`` as the rollout
records it, so a replan is charged to the step that triggered it. Controllers that plan
(``rrtstar``, ``oracle``) also report the time per (re)plan and plans per episode from
their ``stats``. The training loop's speed is the agents' (``agents.perf``).
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np

import bench
from bench.errors import BenchError, UnknownNameError
from bench.harness.controllers import make_controller
from bench.harness.defenses import available_defenses, make_defense
from bench.harness.rollout import rollout


def env_steps_per_s(seconds: float = 2.0, seed: int = 0, perceive: bool = False,
                    **env_kwargs: Any) -> float:
    """Steps/s of one env through ``gymnasium.make`` with uniform random actions.

    Episode resets are included (they are part of the work of any rollout); with
    ``perceive`` each step also builds the controller's Perception (and its scan).
    """
    env = gym.make(bench.ENV_ID, **env_kwargs)
    base = env.unwrapped
    env.reset(seed=seed)
    acts = np.random.default_rng(seed).uniform(-1, 1, (4096, 2)).astype(np.float32)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for a in acts[:512]:
            _, _, term, trunc, _ = env.step(a)
            if perceive:
                base.perceive()  # type: ignore[attr-defined]
            if term or trunc:
                env.reset()
        n += 512
    return n / (time.perf_counter() - t0)


def env_report(seconds: float) -> dict[str, Any]:
    base = env_steps_per_s(seconds)
    out: dict[str, Any] = {
        "env_steps_per_s": round(base),
        "env_steps_per_s_attack": round(env_steps_per_s(seconds, attack="onpath")),
        "env_steps_per_s_by_obstacles": {},
        "scan_ms_per_step": {},
    }
    for n in (10, 40, 160):
        out["env_steps_per_s_by_obstacles"][str(n)] = round(
            env_steps_per_s(seconds, n_obstacles=n, corridor_halfwidth=max(12.0, n / 4)))
    for rays in (72, 360):  # the range scan's extra cost per step (perceive() each step)
        with_scan = env_steps_per_s(seconds, scan_rays=rays, perceive=True)
        without = env_steps_per_s(seconds, perceive=True)
        out["scan_ms_per_step"][str(rays)] = round(1e3 / with_scan - 1e3 / without, 4)
    return out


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
    env = gym.make(bench.ENV_ID, attack=attack, attack_params=attack_params or {})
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


# RRT*'s decisions where they cost least and most: clean, the paper's attack, the blockade
PLANNER_LEVELS: dict[str, tuple[str | None, dict[str, Any]]] = {
    "clean": (None, {}), "paper": ("onpath", {"n_phantoms": 1}), "blockade": ("blockade", {})}


def planner_cost(name: str, episodes: int, seed: int) -> dict[str, Any]:
    """Where a planning controller's decision time goes, per level of
    :data:`PLANNER_LEVELS`: the mean decision per step, the share of it spent planning,
    and of the planning the share inside the Python motion checks (``stats.check_ms``,
    timed around each ``checkMotion`` callback); the rest of a plan is OMPL's own work
    (sampling, nearest neighbours, Dubins distances, rewiring) and its calls into Python
    (termination, goal). Same seeds on every level."""
    out: dict[str, Any] = {}
    for level, (attack, params) in PLANNER_LEVELS.items():
        env = gym.make(bench.ENV_ID, attack=attack, attack_params=params)
        steps, plan, check, its, plans = [], [], [], [], 0
        for k in range(episodes):
            ctrl = make_controller(name)
            tr = rollout(env, ctrl, seed=seed + k)
            steps.extend(tr.decision_ms.tolist())
            st = ctrl.stats  # type: ignore[attr-defined]
            plan.extend(st.plan_ms)
            check.extend(st.check_ms)
            its.extend(st.iterations)
            plans += st.plans
        env.close()
        decide, planned = float(np.sum(steps)), float(np.sum(plan))
        out[level] = {
            "decision_ms_per_step": decide / max(len(steps), 1),
            "plan_share_of_decisions": planned / decide if decide else float("nan"),
            "check_share_of_plans": float(np.sum(check)) / planned if planned else float("nan"),
            "plans_per_episode": plans / episodes,
            "iterations_per_plan": float(np.mean(its)) if its else float("nan"),
            "us_per_iteration_outside_checks":
                1e3 * (planned - float(np.sum(check))) / max(int(np.sum(its)), 1)}
    return out


def defense_cost(episodes: int, seed: int, scan_rays: int = 72) -> dict[str, Any]:
    """Decision time per step (ms) of each built-in defense, as the rollout records it
    (``assess`` and ``recover``: the filtering is the harness's), on the same seeded ``blind``
    episodes under the paper's attack, with the range scan on."""
    env = gym.make(bench.ENV_ID, attack="onpath", scan_rays=scan_rays)
    out: dict[str, Any] = {}
    for name in available_defenses():
        ms: list[float] = []
        for k in range(episodes):
            tr = rollout(env, make_controller("blind"), seed=seed + k,
                         defense=make_defense(name))
            ms.extend(tr.defense_ms.tolist())
        out[name] = {**_summary(ms), "steps": len(ms)}
    env.close()
    return out
