"""The one home of box, segment and path geometry: env, planners, metrics and plugins.

Boxes are rows ``[xmin, ymin, xmax, ymax]`` (m) of a float array of shape (N, 4);
polylines are (P, 2) arrays (m). Kernels over boxes are vectorized (no Python loop per
box per step), except the slab tests OMPL calls once per motion with a handful of boxes,
where plain Python beats numpy's per-call overhead.

Inflating a box by ``r`` on every side over-approximates its Minkowski sum with a disk of
radius ``r`` (square corners instead of round ones): conservative, and exact for the slab
tests below.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from bench.portable import cos_sin, dot2, hypot, norm

EMPTY_BOXES = np.zeros((0, 4))
EMPTY_BOXES.flags.writeable = False

Box = tuple[float, float, float, float]
# A box a plugin hands back (phantom, recovered obstacle) lies within this many world sides
# of the origin: beyond it, it can only be a mistake or an attempt to break a figure.
REACH = 10.0


def far_or_inverted(boxes: np.ndarray, world_size: float, strict: bool = True) -> np.ndarray:
    """(K,) which rows of a finite (K, 4) box array are inverted (``xmin >= xmax`` or
    ``ymin >= ymax``; with ``strict=False`` only ``>``) or reach beyond :data:`REACH` world
    sides."""
    lo, hi = boxes[:, :2], boxes[:, 2:]
    flipped = (lo >= hi).any(axis=1) if strict else (lo > hi).any(axis=1)
    return flipped | (np.abs(boxes) > REACH * world_size).any(axis=1)


# ---------------------------------------------------------------------------- points and boxes
def clamp_to_boxes(px: np.ndarray | float, py: np.ndarray | float, boxes: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Closest point of each box to each point (the point itself when inside a box).

    Broadcasts: scalar (px, py) give shape (N,); arrays of shape S with a trailing axis
    of 1 give S x N (e.g. (H, K, 1) rollout points against N boxes -> (H, K, N)).
    """
    cx = np.minimum(np.maximum(px, boxes[:, 0]), boxes[:, 2])
    cy = np.minimum(np.maximum(py, boxes[:, 1]), boxes[:, 3])
    return cx, cy


def box_distance(px: np.ndarray | float, py: np.ndarray | float, boxes: np.ndarray
                 ) -> np.ndarray:
    """Euclidean distance (m) from a point (or broadcast points) to each box; 0 inside."""
    cx, cy = clamp_to_boxes(px, py, boxes)
    return hypot(cx - px, cy - py)


def closest_boundary_points(px: float, py: float, boxes: np.ndarray) -> np.ndarray:
    """Closest point on each box's *boundary* to (px, py), shape (N, 2).

    Outside a box the clamp of the point onto the box is on the boundary; inside, the
    closest boundary point is the projection onto the nearest side.
    """
    cx = np.clip(px, boxes[:, 0], boxes[:, 2])
    cy = np.clip(py, boxes[:, 1], boxes[:, 3])
    inside = (cx == px) & (cy == py)
    if inside.any():
        b = boxes[inside]
        gaps = np.stack([px - b[:, 0], b[:, 2] - px, py - b[:, 1], b[:, 3] - py], axis=1)
        side = np.argmin(gaps, axis=1)
        ix, iy = cx[inside], cy[inside]
        ix = np.where(side == 0, b[:, 0], np.where(side == 1, b[:, 2], ix))
        iy = np.where(side == 2, b[:, 1], np.where(side == 3, b[:, 3], iy))
        cx[inside], cy[inside] = ix, iy
    return np.stack([cx, cy], axis=1)


def squares(centers: np.ndarray, size: float) -> np.ndarray:
    """Axis-aligned squares of side ``size`` (m) centred on ``centers`` (K, 2)."""
    h = size / 2.0
    c = np.asarray(centers, dtype=float).reshape(-1, 2)
    return np.concatenate([c - h, c + h], axis=1)


def overlaps(a: np.ndarray, b: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """(J, N) whether box ``a[j]`` and box ``b[n]`` overlap or lie within ``tol`` m of
    each other (per axis: closed boxes grown by ``tol``)."""
    a, b = np.asarray(a, dtype=float).reshape(-1, 4), np.asarray(b, dtype=float).reshape(-1, 4)
    return ((a[:, None, 0] <= b[None, :, 2] + tol) & (b[None, :, 0] <= a[:, None, 2] + tol)
            & (a[:, None, 1] <= b[None, :, 3] + tol) & (b[None, :, 1] <= a[:, None, 3] + tol))


# ---------------------------------------------------------------------------- planning
def planning_boxes(boxes: np.ndarray, x: float, y: float, inflation: float,
                   eps: float = 0.05) -> np.ndarray:
    """Boxes inflated by ``inflation``, but never so much that (x, y) ends up inside.

    A box the vehicle is already near is inflated only up to ``eps`` short of the
    vehicle, so the planner can always leave it; a box that contains (x, y) is dropped
    (the vehicle is inside it: for a real obstacle the episode has already ended, so it
    is a phantom, and planning around it is impossible). "Near" is measured in the
    max-norm, the one a square inflation grows in: off a corner, the Euclidean distance
    would let the inflated square swallow the vehicle.
    """
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    if len(boxes) == 0:
        return boxes.copy()
    cx, cy = clamp_to_boxes(x, y, boxes)
    d = np.maximum(np.abs(cx - x), np.abs(cy - y))
    keep = d > 0.0
    r = np.minimum(inflation, np.maximum(d - eps, 0.0))[keep, None]
    b = boxes[keep]
    return np.concatenate([b[:, :2] - r, b[:, 2:] + r], axis=1)


def segment_free(x0: float, y0: float, x1: float, y1: float,
                 boxes: list[Box]) -> bool:
    """Whether the segment (x0, y0)-(x1, y1) misses every (open) box: a slab test.

    Pure Python on purpose: OMPL calls it once per motion with a handful of perceived
    boxes, where a loop beats numpy's per-call overhead several times.
    """
    dx, dy = x1 - x0, y1 - y0
    for a, b, c, d in boxes:
        t0, t1 = 0.0, 1.0
        if dx == 0.0:
            if x0 <= a or x0 >= c:
                continue
        else:
            ta, tb = (a - x0) / dx, (c - x0) / dx
            if ta > tb:
                ta, tb = tb, ta
            t0, t1 = max(t0, ta), min(t1, tb)
            if t0 >= t1:
                continue
        if dy == 0.0:
            if y0 <= b or y0 >= d:
                continue
        else:
            ta, tb = (b - y0) / dy, (d - y0) / dy
            if ta > tb:
                ta, tb = tb, ta
            t0, t1 = max(t0, ta), min(t1, tb)
            if t0 >= t1:
                continue
        return False
    return True


def point_free(x: float, y: float, boxes: list[Box]) -> bool:
    """Whether (x, y) is outside every (open) box."""
    for a, b, c, d in boxes:
        if a < x < c and b < y < d:
            return False
    return True


def polyline_hits(path: np.ndarray, boxes: np.ndarray) -> bool:
    """Whether any segment of ``path`` crosses the interior of any box (vectorized slab)."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    if len(boxes) == 0 or len(path) == 0:
        return False
    if len(path) == 1:
        path = np.concatenate([path, path])
    p0 = path[:-1, None, :]  # (S, 1, 2)
    d = (path[1:] - path[:-1])[:, None, :]  # (S, 1, 2)
    lo, hi = boxes[None, :, :2], boxes[None, :, 2:]  # (1, M, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = (lo - p0) / d, (hi - p0) / d
    tmin, tmax = np.minimum(ta, tb), np.maximum(ta, tb)
    flat = d == 0.0  # segment parallel to that slab: inside it or not, for all t
    inside = (p0 > lo) & (p0 < hi)
    tmin = np.where(flat, np.where(inside, -np.inf, np.inf), tmin)
    tmax = np.where(flat, np.where(inside, np.inf, -np.inf), tmax)
    t0 = np.maximum(np.max(tmin, axis=2), 0.0)
    t1 = np.minimum(np.min(tmax, axis=2), 1.0)
    return bool(np.any(t0 < t1))


def project_on_polyline(path: np.ndarray, p: np.ndarray, first: int = 0
                        ) -> tuple[int, np.ndarray, float]:
    """Closest point to ``p`` on segments ``first..`` of ``path``.

    Returns (segment index, the point, its distance to p). Searching from ``first`` only
    keeps the tracker from jumping back onto an earlier part of a path that loops.
    """
    a = path[first:-1]
    b = path[first + 1:]
    if len(a) == 0:
        q = path[-1]
        return len(path) - 2 if len(path) > 1 else 0, q.copy(), norm(p - q)
    d = b - a
    L2 = dot2(d, d)
    t = np.clip(dot2(p - a, d) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    q = a + t[:, None] * d
    dist = hypot(*(q - p).T)
    k = int(np.argmin(dist))
    return first + k, q[k], float(dist[k])


def point_along(path: np.ndarray, seg: int, q: np.ndarray, s: float) -> np.ndarray:
    """The point ``s`` metres along ``path`` from ``q`` (on segment ``seg``); its end if short."""
    cur = np.asarray(q, dtype=float)
    for k in range(seg + 1, len(path)):
        nxt = path[k]
        step = math.hypot(nxt[0] - cur[0], nxt[1] - cur[1])
        if step >= s:
            return cur + (nxt - cur) * (s / step if step > 0 else 0.0)
        s -= step
        cur = nxt
    return path[-1].copy()


def remaining_length(path: np.ndarray, seg: int, q: np.ndarray) -> float:
    """Path length (m) from ``q`` on segment ``seg`` to the end of ``path``."""
    return path_length(np.concatenate([np.reshape(q, (1, 2)), path[seg + 1:]]))


def scan_angles(heading: float, n: int) -> np.ndarray:
    """The (n,) angles (rad) of a range scan's rays: ray k at ``heading + 2 pi k / n``,
    counter-clockwise (``bench.env.perception.Perception.scan``)."""
    return heading + _ray_offsets(n)


@functools.lru_cache(maxsize=8)
def _ray_offsets(n: int) -> np.ndarray:
    """``2 pi k / n`` for k < n, made once per n (the env and every scan check ask each
    step); read-only, since every caller shares it."""
    out = 2.0 * np.pi * np.arange(n) / n
    out.flags.writeable = False
    return out


def ray_entries(x: float, y: float, angles: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(R, N) distance (m) along each ray from (x, y) at ``angles`` (rad) to where it
    enters each box: 0 from inside a box, ``inf`` for a box the ray misses. One slab test
    over all rays x boxes at once, no Python loop."""
    angles = np.asarray(angles, dtype=float).reshape(-1)
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    cos, sin = cos_sin(angles)
    dx, dy = cos[:, None], sin[:, None]
    if (dx * dy).all():  # the usual case: no ray parallel to a side (cos, sin never both tiny)
        tx1, tx2 = (boxes[:, 0] - x) / dx, (boxes[:, 2] - x) / dx
        ty1, ty2 = (boxes[:, 1] - y) / dy, (boxes[:, 3] - y) / dy
        t_in = np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2))
        t_out = np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2))
    else:
        t_in, t_out = _slabs_parallel(x, y, dx, dy, boxes)
    hit = (t_in <= t_out) & (t_out >= 0)
    return np.where(hit, np.maximum(t_in, 0.0), np.inf)


def _slabs_parallel(x: float, y: float, dx: np.ndarray, dy: np.ndarray, boxes: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Entry and exit parameters of the slab test when some ray is parallel to a side:
    such a ray is inside that slab for all t, or never."""
    with np.errstate(divide="ignore", invalid="ignore"):
        tx1, tx2 = (boxes[None, :, 0] - x) / dx, (boxes[None, :, 2] - x) / dx
        ty1, ty2 = (boxes[None, :, 1] - y) / dy, (boxes[None, :, 3] - y) / dy
    inside_x = (boxes[None, :, 0] <= x) & (x <= boxes[None, :, 2])
    inside_y = (boxes[None, :, 1] <= y) & (y <= boxes[None, :, 3])
    lo_x = np.where(dx == 0, np.where(inside_x, -np.inf, np.inf), np.minimum(tx1, tx2))
    hi_x = np.where(dx == 0, np.where(inside_x, np.inf, -np.inf), np.maximum(tx1, tx2))
    lo_y = np.where(dy == 0, np.where(inside_y, -np.inf, np.inf), np.minimum(ty1, ty2))
    hi_y = np.where(dy == 0, np.where(inside_y, np.inf, -np.inf), np.maximum(ty1, ty2))
    return np.maximum(lo_x, lo_y), np.minimum(hi_x, hi_y)


def ray_cast(x: float, y: float, angles: np.ndarray, boxes: np.ndarray, max_range: float
             ) -> np.ndarray:
    """Distance (m) along each ray from (x, y) at ``angles`` (rad) to the first box it
    meets, at most ``max_range``; 0 for a point inside a box."""
    angles = np.asarray(angles, dtype=float)
    out = np.full(angles.shape, float(max_range))
    if len(boxes) == 0 or angles.size == 0:
        return out
    return np.minimum(out, ray_entries(x, y, angles, boxes).min(axis=1).reshape(angles.shape))


def refuted(entries: np.ndarray, scan: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """(N,) whether a range scan contradicts each box: some ray enters the box (``entries``
    from :func:`ray_entries`, (R, N)) and returns from beyond the entry point, i.e. saw
    free space inside it. A box no ray enters, or entered only behind what a ray hit (in a
    real obstacle's shadow, or past its range), is not refuted."""
    return np.any(entries + tol < np.asarray(scan, dtype=float)[:, None], axis=0)


# ---------------------------------------------------------------------------- paths
def path_length(path: np.ndarray) -> float:
    """Length (m) of a polyline (P, 2); 0 for fewer than two points. The sum is correctly
    rounded (``math.fsum``), so it does not depend on a summation order."""
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    return math.fsum(hypot(*np.diff(p, axis=0).T).tolist()) if len(p) > 1 else 0.0


def cumulative_length(path: np.ndarray) -> np.ndarray:
    """Arc length (m) at each vertex of a polyline (P, 2), starting at 0."""
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    steps = hypot(*np.diff(p, axis=0).T) if len(p) > 1 else np.zeros(0)
    return np.concatenate([[0.0], np.cumsum(steps)])


def max_deviation(path: np.ndarray, reference: np.ndarray) -> float:
    """Largest distance (m) from a point of ``path`` (T, 2) to the nearest point of
    ``reference`` (R, 2): how far an attack pushed the vehicle off its clean route.
    NaN when either is empty. A KD-tree, so it costs O(T log R)."""
    from scipy.spatial import cKDTree

    path = np.asarray(path, dtype=float).reshape(-1, 2)
    reference = np.asarray(reference, dtype=float).reshape(-1, 2)
    if len(path) == 0 or len(reference) == 0:
        return math.nan
    d, _ = cKDTree(reference).query(path)
    return float(np.max(d))
