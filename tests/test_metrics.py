"""Intervals against known values, and the aggregates built on them."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from bench.analysis.metrics import paired_differences, summarize, wilson
from bench.geometry import max_deviation
from bench.harness.rows import NO_DEFENSE, add_derived


@pytest.mark.parametrize(("k", "n", "lo", "hi"), [
    # Wilson score intervals, z = 1.96 (e.g. Newcombe 1998, Table I; Brown, Cai & DasGupta 2001)
    (8, 10, 0.4902, 0.9433),
    (0, 10, 0.0, 0.2775),
    (10, 10, 0.7225, 1.0),
    (81, 263, 0.2553, 0.3662),
    (15, 148, 0.0624, 0.1605),
    (1, 29, 0.0061, 0.1718),
])
def test_wilson_known_values(k, n, lo, hi):
    got = wilson(k, n)
    assert got == pytest.approx((lo, hi), abs=1e-4)


def test_wilson_properties():
    assert all(math.isnan(v) for v in wilson(0, 0))
    for n in (1, 7, 50):
        for k in range(n + 1):
            lo, hi = wilson(k, n)
            assert 0 <= lo <= k / n <= hi <= 1
    # Narrower with more data at the same rate.
    assert np.diff(wilson(50, 100)) < np.diff(wilson(5, 10))


def _rows(controller, level, outcomes, steps, paths):
    return [{"controller": controller, "level": level, "attack": "none" if level == "clean"
             else "onpath", "intensity": 0.0 if level == "clean" else 1.0, "episode": i,
             "seed": i, "outcome": o, "steps": s, "path_length": p, "path_ratio": p / 10,
             "phantom_contacts": 0, "clipped_actions": 0, "mean_decision_ms": 1.0,
             **NO_DEFENSE}
            for i, (o, s, p) in enumerate(zip(outcomes, steps, paths, strict=True))]


def test_moving_levels_pair_with_the_clean_level_of_the_same_env():
    from bench.harness.suite import parse_suite

    s = parse_suite({"name": "m", "controllers": ["apf"], "env": {"max_steps": 50}, "levels": [
        {"label": "clean", "attack": "none"},
        {"label": "paper", "attack": "onpath"},
        {"label": "clean-moving", "attack": "none", "env": {"n_moving": 2}},
        {"label": "paper-moving", "attack": "onpath", "env": {"n_moving": 2}},
        {"label": "fast", "attack": "onpath", "env": {"n_moving": 2, "moving_speed": 1.0}}]})
    assert [s.clean_of(lv) for lv in s.levels] == ["clean", "clean", "clean-moving",
                                                    "clean-moving", None]
    assert s.level_env(s.level("paper-moving")) == {"max_steps": 50, "n_moving": 2}
    df = pd.DataFrame(_rows("a", "clean", ["success"] * 2, [100, 100], [10, 10])
                      + _rows("a", "clean-moving", ["success"] * 2, [100, 100], [12, 12])
                      + _rows("a", "paper-moving", ["success"] * 2, [100, 100], [15, 16])
                      + _rows("a", "fast", ["success"] * 2, [100, 100], [15, 16]))
    df = add_derived(df, {lv.label: s.clean_of(lv) for lv in s.levels})
    got = df.groupby("level", sort=False)["extra_path_vs_clean"].apply(list).to_dict()
    assert got["paper-moving"] == [3.0, 4.0] and got["clean-moving"] == [0.0, 0.0]
    assert all(math.isnan(v) for v in got["fast"])


def test_summarize_and_paired():
    df = pd.DataFrame(
        _rows("a", "clean", ["success"] * 4, [100, 110, 90, 100], [10, 11, 9, 10])
        + _rows("a", "paper", ["success", "trapped", "success", "collision"],
                [150, 200, 130, 40], [15, 20, 13, 4])
        + _rows("b", "clean", ["success"] * 4, [100] * 4, [10] * 4)
        + _rows("b", "paper", ["success"] * 3 + ["error"], [100] * 3 + [-1],
                [10] * 3 + [float("nan")]))
    df = add_derived(df, {"clean": "clean", "paper": "clean"}, {("a", "paper", 0): 3.5})
    assert df.loc[(df.controller == "a") & (df.level == "paper"), "extra_path_vs_clean"].tolist() \
        == [5.0, 9.0, 4.0, -6.0]
    assert math.isnan(df.loc[(df.controller == "b") & (df.episode == 3)
                             & (df.level == "paper"), "extra_steps_vs_clean"].item())
    s = summarize(df, ["a", "b"], ["clean", "paper"])
    assert len(s) == 4
    r = s[(s.controller == "a") & (s.level == "paper")].iloc[0]
    assert r.success_rate == 0.5 and r.successes == 2
    assert (r.success_lo, r.success_hi) == pytest.approx(wilson(2, 4))
    assert r.steps_mean == 140.0  # successes only
    assert r.trapped_rate == 0.25 and r.collision_rate == 0.25
    assert r.deviation_mean == 3.5
    rb = s[(s.controller == "b") & (s.level == "paper")].iloc[0]
    assert rb.errors == 1 and rb.error_rate == 0.25
    p = paired_differences(df, "paper", ["a", "b"]).iloc[0]
    assert (p.a, p.b, p.episodes, p.a_only, p.b_only) == ("a", "b", 4, 0, 1)
    assert p["diff"] == pytest.approx(0.5 - 0.75)


def test_max_deviation():
    ref = np.stack([np.linspace(0, 10, 101), np.zeros(101)], axis=1)
    path = ref.copy()
    path[50, 1] = 3.0
    assert max_deviation(path, ref) == pytest.approx(3.0)
    assert max_deviation(ref, ref) == 0.0


def test_robustness_over_training_seeds_splits_episodes_by_agent(tmp_path):
    from bench.analysis.robustness import agent_names, robustness_md

    for k in range(3):  # a controller of three agents, however many are shipped
        (tmp_path / f"seed{k}").mkdir()
        (tmp_path / f"seed{k}" / "card.json").write_text('{"complete": true}')
        (tmp_path / f"seed{k}" / "actor.safetensors").write_bytes(b"")  # only its presence
    from bench.harness.suite import ControllerEntry

    ctrls = [ControllerEntry("ddpg", "ddpg", {"checkpoint_dir": str(tmp_path)}),
             ControllerEntry("apf", "apf")]
    assert agent_names(ctrls) == {"ddpg": ["seed0", "seed1", "seed2"]}  # apf: no hook
    # Episode seed s runs agent s % 3: agent seed0 always succeeds, seed1 never, seed2 half.
    outcomes = ["success", "collision", "success", "success", "collision", "collision"] * 2
    rows = [{"controller": "ddpg", "level": lv, "seed": s, "outcome": o}
            for lv in ("clean", "paper") for s, o in enumerate(outcomes)]
    md = robustness_md(pd.DataFrame(rows), ctrls, ["clean", "paper"], ["paper"])
    lines = {ln.split(" | ")[0].strip("| "): ln for ln in md.splitlines() if ln.startswith("|")}
    assert lines["seed0"] == "| seed0 | 100 | 100 | paper 100 | 100 |"
    assert lines["seed1"] == "| seed1 | 0 | 0 | paper 0 | 0 |"
    assert lines["seed2"] == "| seed2 | 50 | 50 | paper 50 | 50 |"
    assert lines["IQM [95 % CI]"].startswith("| IQM [95 % CI] | 50 [")  # 3 agents: their mean
    assert "median agent `seed2`" in md
