"""Box association over steps, shared by the defenses that follow boxes in the world."""

from __future__ import annotations

import numpy as np


def associate(prev: np.ndarray, cur: np.ndarray, gate: float) -> np.ndarray:
    """For each current box (N, 4) the index of the previous box (M, 4) it continues, or
    -1: greedy one-to-one matching by the largest corner displacement (m), nearest pairs
    first, none farther than ``gate`` m."""
    match = np.full(len(cur), -1, dtype=int)
    if len(prev) == 0 or len(cur) == 0:
        return match
    d = np.abs(cur[:, None, :] - prev[None, :, :]).max(axis=2)  # (N, M)
    order = np.argsort(d, axis=None, kind="stable")
    used_c, used_p = np.zeros(len(cur), bool), np.zeros(len(prev), bool)
    for k in order:
        i, j = divmod(int(k), len(prev))
        if d[i, j] > gate:
            break
        if not used_c[i] and not used_p[j]:
            match[i], used_c[i], used_p[j] = j, True, True
    return match


def displacement(prev: np.ndarray, cur: np.ndarray, match: np.ndarray) -> np.ndarray:
    """Largest corner displacement (m) of each matched current box; NaN if unmatched."""
    out = np.full(len(cur), np.nan)
    ok = match >= 0
    if ok.any():
        out[ok] = np.abs(cur[ok] - prev[match[ok]]).max(axis=1)
    return out
