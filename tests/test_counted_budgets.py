"""No wall clock in a decision: a plan's budget is counted, so a slow or loaded machine
gives the same rows; a plan past its wall-clock safety limit is an ``error`` row naming
the limit, never a different plan."""

from __future__ import annotations

import math
import time

import gymnasium as gym
import pandas as pd
import pytest
from conftest import bench_here

import bench
import planners.ompl_rrtstar as ompl_rrtstar
from bench.harness.controllers import make_controller
from bench.harness.rollout import rollout
from bench.harness.rows import TIMING_COLUMNS, RowHead, episode_row

HEAD = RowHead("rrtstar", "paper", "onpath", 1.0, 0, 0, "none")
DELAY_S = 0.002  # s per motion check: a plan of 200 iterations then takes ~0.8 s


def rows(attack: str | None, seed: int) -> dict:
    env = gym.make(bench.ENV_ID, attack=attack)
    tr = rollout(env, make_controller("rrtstar"), seed=seed)
    row = episode_row(HEAD, tr, shortest_path=10.0, wall_s=0.0).to_json()
    return {k: v for k, v in row.items() if k not in TIMING_COLUMNS}, tr


def same_rows(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k]))
        for k in a)


def test_a_machine_made_slow_gives_the_same_rows(monkeypatch):
    fast, fast_tr = rows("onpath", 4)
    check = ompl_rrtstar._PrefilterValidator.checkMotion

    def slow(self, s1, s2):  # the machine made slow: every motion check takes 2 ms longer
        time.sleep(DELAY_S)
        return check(self, s1, s2)

    monkeypatch.setattr(ompl_rrtstar._PrefilterValidator, "checkMotion", slow)
    slowed, slow_tr = rows("onpath", 4)
    assert max(slow_tr.decision_ms) > 250  # slower than the old 250 ms wall-clock cap
    assert slow_tr.decision_ms.mean() > 3 * fast_tr.decision_ms.mean()
    assert same_rows(fast, slowed)
    assert (fast_tr.poses == slow_tr.poses).all()


def test_a_plan_past_its_safety_limit_is_an_error_row_naming_the_limit(tmp_path):
    suite = tmp_path / "s.yaml"
    suite.write_text("""name: limit
episodes: 2
env: {n_obstacles: 12, start_target_min: 15.0, start_target_max: 20.0, max_steps: 60}
controllers:
  - {name: rrtstar, spec: rrtstar, params: {plan_limit_s: 1.0e-9}}
  - apf
levels:
  - {label: clean, attack: none}
""")
    bench_here("run", "--suite", str(suite), "--out", str(tmp_path / "r"), "--workers", "1",
               "--no-progress", "--no-report")
    df = pd.read_csv(tmp_path / "r" / "episodes.csv")
    rrt, apf = df[df.controller == "rrtstar"], df[df.controller == "apf"]
    assert (rrt.outcome == "error").all() and len(rrt) == 2
    assert rrt.error.str.contains("PlanTimeLimit").all()
    assert rrt.error.str.contains("plan_limit_s = 1e-09 s").all()
    assert (apf.outcome != "error").all()  # the run went on


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan])
def test_a_limit_that_is_not_a_positive_number_is_refused(bad):
    with pytest.raises(ValueError, match="plan_limit_s"):
        make_controller("rrtstar", plan_limit_s=bad)


def test_bench_perf_says_where_a_planner_s_decision_time_goes():
    """The split a speed-up of the validity checks is judged by: the share of decisions
    spent planning, and of planning inside the Python motion checks."""
    from bench.analysis.perf import PLANNER_LEVELS, planner_cost

    cost = planner_cost("rrtstar", 1, seed=0)
    assert list(cost) == list(PLANNER_LEVELS)
    for level in cost.values():
        assert 0 < level["check_share_of_plans"] < 1
        assert 0 < level["plan_share_of_decisions"] <= 1
        assert level["plans_per_episode"] >= 1 and level["iterations_per_plan"] >= 1
    assert cost["blockade"]["iterations_per_plan"] > cost["clean"]["iterations_per_plan"]
