"""The one bootstrap behind every interval of a mean in the tables: seeded percentile
intervals from :func:`scipy.stats.bootstrap` (B. Efron, R. Tibshirani, "An Introduction
to the Bootstrap", 1993), so the same rows always give the same table.

- :func:`mean_ci`: a mean over episodes (``summary.csv``, paired differences);
  :func:`mean_cis` the same for many samples at once (one scipy call per sample size:
  a fresh generator seeded alike draws the same resamples for every sample of a size, so
  each interval equals its own :func:`mean_ci` exactly);
- :func:`iqm_ci`: the interquartile mean over training seeds (rliable's IQM: R. Agarwal
  et al., "Deep RL at the Edge of the Statistical Precipice", NeurIPS 2021);
- :func:`stratified_iqm_ci`: the IQM over agents of their success rates, each agent's
  episodes resampled on their own (scipy resamples each sample apart: a stratified
  bootstrap);
- :func:`poi_ci`: the probability that a seed of one recipe beats a seed of another.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy.stats import bootstrap, trim_mean

__all__ = ["LEVEL", "RESAMPLES", "SEED", "iqm_ci", "mean_ci", "mean_cis", "poi_ci",
           "stratified_iqm_ci"]

RESAMPLES = 2000
SEED = 12345
LEVEL = 0.95
Interval = tuple[float, float, float]  # (estimate, low, high)
_BATCH_FLOATS = 8_000_000  # resampled values held at once by mean_cis (64 MB)


def _interval(samples: tuple[np.ndarray, ...], statistic: Callable[..., np.ndarray]
              ) -> tuple[np.ndarray, np.ndarray]:
    """Bounds along the last axis of the samples (a row per interval when 2-D)."""
    r = bootstrap(samples, statistic, n_resamples=RESAMPLES, method="percentile",
                  confidence_level=LEVEL, vectorized=True, axis=-1,
                  random_state=np.random.default_rng(SEED))
    return np.asarray(r.confidence_interval.low), np.asarray(r.confidence_interval.high)


def _bounds(samples: tuple[np.ndarray, ...], statistic: Callable[..., np.ndarray]
            ) -> tuple[float, float]:
    lo, hi = _interval(samples, statistic)
    return float(lo), float(hi)


def _mean(s: np.ndarray, axis: int) -> np.ndarray:
    # Row by row: numpy's sum over the last axis of a 3-D array can differ in the last bit
    # from that of each 2-D row (resamples x size), which a lone sample gets.
    if s.ndim == 3 and axis in (-1, 2):
        return np.stack([np.mean(r, axis=-1) for r in s])
    return np.asarray(np.mean(s, axis=axis))


def mean_cis(samples: Sequence[np.ndarray | Sequence[float]]) -> list[Interval]:
    """:func:`mean_ci` of each sample; the samples of one size share a scipy call."""
    out: list[Interval] = []
    by_size: dict[int, list[int]] = {}
    finite = []
    for i, x in enumerate(samples):
        a = np.asarray(x, dtype=float)
        a = a[np.isfinite(a)]
        finite.append(a)
        if len(a) == 0:
            out.append((math.nan, math.nan, math.nan))
            continue
        m = float(a.mean())
        out.append((m, m, m))
        if len(a) > 1 and not np.all(a == a[0]):
            by_size.setdefault(len(a), []).append(i)
    for n, idx in by_size.items():
        rows = max(1, _BATCH_FLOATS // (RESAMPLES * n))
        for k in range(0, len(idx), rows):
            chunk = idx[k:k + rows]
            lo, hi = _interval((np.stack([finite[i] for i in chunk]),), _mean)
            for i, a, b in zip(chunk, lo, hi, strict=True):
                out[i] = (out[i][0], float(a), float(b))
    return out


def mean_ci(x: np.ndarray | Sequence[float]) -> Interval:
    """Mean of the finite values and its interval; NaN when none, the point when one or
    all equal."""
    return mean_cis([x])[0]


def iqm_ci(x: np.ndarray | Sequence[float]) -> Interval:
    """IQM over seeds and its interval; one seed has none (NaN bounds)."""
    a = np.asarray(x, dtype=float)
    m = float(trim_mean(a, 0.25))
    if len(a) < 2:
        return m, math.nan, math.nan
    if np.all(a == a[0]):
        return m, m, m
    return (m, *_bounds((a,), lambda s, axis: trim_mean(s, 0.25, axis=axis)))


def stratified_iqm_ci(groups: Sequence[np.ndarray]) -> Interval:
    """IQM over groups of their means (an agent's success rate over its episodes), each
    group resampled within itself; a group of one episode stays that episode."""
    groups = [np.asarray(g, dtype=float) for g in groups]
    m = float(trim_mean([g.mean() for g in groups], 0.25))
    if all(len(g) < 2 or np.all(g == g[0]) for g in groups):
        return m, m, m

    def stat(*gs: np.ndarray, axis: int = -1) -> np.ndarray:
        return np.asarray(trim_mean(np.stack([g.mean(axis=axis) for g in gs], axis=-1), 0.25,
                                    axis=-1))

    # scipy needs two observations per sample; a single one is repeated (its mean holds)
    samples = tuple(g if len(g) > 1 else np.repeat(g, 2) for g in groups)
    return (m, *_bounds(samples, stat))


def poi_ci(x: np.ndarray | Sequence[float], y: np.ndarray | Sequence[float]) -> Interval:
    """P(a seed of x beats a seed of y), ties half, and its interval (none with one seed
    on a side)."""
    def stat(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
        gt = (a[..., :, None] > b[..., None, :]).mean(axis=(-2, -1))
        eq = (a[..., :, None] == b[..., None, :]).mean(axis=(-2, -1))
        return np.asarray(gt + 0.5 * eq)

    a, b = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    p = float(stat(a, b))
    if min(len(a), len(b)) < 2:
        return p, math.nan, math.nan
    if np.all(np.concatenate([a, b]) == a[0]):
        return p, p, p
    return (p, *_bounds((a, b), stat))
