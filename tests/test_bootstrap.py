"""The one bootstrap of every table: seeded percentile intervals, their edge cases, and
the tables that use it."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import bootstrap

from bench.analysis import bootstrap as bs
from bench.analysis.bootstrap import iqm_ci, mean_ci, mean_cis, poi_ci, stratified_iqm_ci
from bench.analysis.metrics import summarize
from bench.harness.rows import NO_DEFENSE


def test_mean_ci_matches_normal_theory_and_is_reproducible():
    rng = np.random.default_rng(0)
    x = rng.normal(10.0, 2.0, size=400)
    m, lo, hi = mean_ci(x)
    se = x.std(ddof=1) / math.sqrt(len(x))
    assert m == pytest.approx(x.mean())
    assert lo == pytest.approx(m - 1.96 * se, abs=0.25 * se)
    assert hi == pytest.approx(m + 1.96 * se, abs=0.25 * se)
    assert mean_ci(x) == (m, lo, hi)  # seeded: the same rows, the same interval


def test_mean_ci_edge_cases():
    assert mean_ci([5.0, 5.0, 5.0]) == (5.0, 5.0, 5.0)
    assert mean_ci([7.0]) == (7.0, 7.0, 7.0)
    assert all(math.isnan(v) for v in mean_ci([]))
    assert mean_ci([1.0, float("nan"), 3.0])[0] == 2.0  # NaN rows are ignored


def test_many_intervals_at_once_are_each_sample_s_own_exactly(monkeypatch):
    """Samples of a size share one scipy call (in chunks): each interval is, bit for bit,
    scipy's for that sample alone with the same seed."""
    monkeypatch.setattr(bs, "_BATCH_FLOATS", 3 * bs.RESAMPLES * 50)  # chunks of 3 rows
    rng = np.random.default_rng(1)
    samples = [rng.integers(-1, 2, 50).astype(float) for _ in range(7)]
    samples += [rng.normal(size=n) for n in (2, 13, 13, 200)]
    samples += [np.array([4.0, np.nan, 6.0]), np.ones(9), np.array([]), np.array([3.0])]
    got = mean_cis(samples)
    for x, (m, lo, hi) in zip(samples, got, strict=True):
        a = x[np.isfinite(x)]
        if len(a) < 2 or np.all(a == a[0]):
            assert (m, lo, hi) == mean_ci(a) and (len(a) == 0 or lo == hi == m)
            continue
        r = bootstrap((a,), np.mean, n_resamples=bs.RESAMPLES, method="percentile",
                      confidence_level=bs.LEVEL, random_state=np.random.default_rng(bs.SEED))
        assert (m, lo, hi) == (a.mean(), r.confidence_interval.low, r.confidence_interval.high)


def test_iqm_and_probability_of_improvement():
    m, lo, hi = iqm_ci(np.array([0.2, 0.5, 0.9, 1.0]))
    assert m == pytest.approx(0.7) and lo <= m <= hi
    assert iqm_ci(np.array([0.4, 0.4])) == (0.4, 0.4, 0.4)
    m, lo, hi = iqm_ci(np.array([0.7]))  # one seed: a point, no interval to print
    assert m == 0.7 and np.isnan(lo) and np.isnan(hi)
    assert np.isnan(poi_ci(np.array([0.9]), np.array([0.1, 0.2]))[1])
    assert poi_ci(np.array([0.9, 0.8, 0.95]), np.array([0.1, 0.2, 0.3]))[0] == 1.0
    p, lo, hi = poi_ci(np.array([0.1, 0.5, 0.9]), np.array([0.1, 0.5, 0.9]))
    assert p == 0.5 and lo < 0.5 < hi


def test_stratified_iqm_resamples_each_agent_within_itself():
    always, never = np.ones(40), np.zeros(40)
    assert stratified_iqm_ci([always, never, always]) == pytest.approx((2 / 3,) * 3)
    rng = np.random.default_rng(1)
    agents = [rng.random(50) < p for p in (0.6, 0.8, 0.9)]
    m, lo, hi = stratified_iqm_ci(agents)
    assert m == pytest.approx(np.mean([a.mean() for a in agents]))  # 3 agents: the mean
    assert lo < m < hi and hi - lo < 0.25
    assert stratified_iqm_ci(agents) == (m, lo, hi)
    half = rng.random(30) < 0.5
    m, lo, hi = stratified_iqm_ci([np.ones(1), half])  # one episode: that episode, always
    assert m == pytest.approx((1.0 + half.mean()) / 2) and lo <= m <= hi


def test_summary_intervals_are_the_bootstrap_s():
    """summary.csv's steps interval is mean_ci over the successful episodes' steps."""
    steps = [100, 120, 90, 150, 130]
    rows = [{"controller": "c", "level": "clean", "attack": "none", "intensity": 0.0,
             "episode": i, "seed": i, "outcome": "success", "steps": s, "path_length": 1.0,
             "path_ratio": 1.0, "extra_path_vs_clean": 0.0, "deviation_vs_clean": 0.0,
             "phantom_contacts": 0, "clipped_actions": 0, "mean_decision_ms": 0.1,
             **NO_DEFENSE}
            for i, s in enumerate(steps)]
    s = summarize(pd.DataFrame(rows)).iloc[0]
    assert (s["steps_mean"], s["steps_lo"], s["steps_hi"]) == mean_ci(steps)
