"""Arithmetic whose last bit is the same on every x86-64 CPU: the one place recorded values
and decisions take their angles, wraps and norms from.

numpy picks a vector kernel per CPU at run time (SSE, AVX2, AVX-512): its array ``sin``,
``cos``, ``tan``, ``exp``, ``arctan2`` (so ``angle``), ``power`` and the BLAS behind ``@``,
``dot`` and ``einsum`` may round the last bit differently on two machines, and one ulp in a
heading can become a different trajectory. The helpers here use only what IEEE 754 rounds
correctly everywhere (``+ - * /``, ``sqrt``, ``fmod``, comparisons) on arrays, and scalar
``math`` (the C library's functions, one element at a time) for the transcendental ones.

Scope: glibc picks one implementation of ``sin``/``cos``/``atan2``/``exp`` for every CPU with
AVX2 and FMA (x86-64-v3: every AVX-512 CPU, Intel since 2013, AMD since 2015), which OMPL's
Dubins arithmetic uses too; older CPUs, other C libraries (musl, macOS) and arm64 have
their own, whose last bits may differ (``docs/reproducibility.md``).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["TWO_PI", "atan2", "cos_sin", "dot2", "hypot", "norm", "tan", "wrap"]

TWO_PI = 2.0 * math.pi


def hypot(dx: np.ndarray | float, dy: np.ndarray | float) -> np.ndarray:
    """Elementwise sqrt(dx^2 + dy^2): three correctly rounded operations (numpy's
    ``hypot`` is the C library's or a vector kernel, depending on the build)."""
    dx = np.asarray(dx, dtype=float)
    dy = np.asarray(dy, dtype=float)
    return np.sqrt(dx * dx + dy * dy)


def norm(v: np.ndarray) -> float:
    """Length of a 2-vector, as :func:`hypot`."""
    return float(hypot(v[0], v[1]))


def dot2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot products over the last axis of length 2, as two products and one sum (``@``
    and ``einsum`` may fuse or reorder them per CPU)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def _each(f: Callable[[float], float], a: np.ndarray | float) -> np.ndarray:
    flat = np.asarray(a, dtype=float)
    out = np.fromiter(map(f, flat.ravel().tolist()), dtype=float, count=flat.size)
    return out.reshape(flat.shape)


def cos_sin(angles: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """(cos, sin) of each angle (rad), by scalar ``math``."""
    return _each(math.cos, angles), _each(math.sin, angles)


def tan(angles: np.ndarray | float) -> np.ndarray:
    """tan of each angle (rad), by scalar ``math``."""
    return _each(math.tan, angles)


def atan2(y: np.ndarray | float, x: np.ndarray | float) -> np.ndarray:
    """Elementwise atan2(y, x) (rad), by scalar ``math``."""
    y, x = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(x, dtype=float))
    out = np.fromiter(map(math.atan2, y.ravel().tolist(), x.ravel().tolist()), dtype=float,
                      count=y.size)
    return out.reshape(y.shape)


def wrap(a: np.ndarray | float) -> np.ndarray:
    """Angles wrapped to [-pi, pi), by a remainder (exact in IEEE 754) and two sums: what
    :func:`bench.env.vehicle.wrap_angle` does for one angle."""
    return (np.asarray(a, dtype=float) + math.pi) % TWO_PI - math.pi
