"""The world: layout sampling (Eq. 1 sizes, checked feasible route), grids, optimal paths.

Obstacles are rows ``[xmin, ymin, xmax, ymax]`` (m) of a float array of shape (N, 4); the
box geometry itself is in :mod:`bench.geometry`. Every kernel here is vectorized over
obstacles: no Python loop per obstacle per step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from bench.env.config import WorldConfig
from bench.geometry import EMPTY_BOXES, box_distance
from bench.portable import cos_sin, norm


@dataclass
class Layout:
    obstacles: np.ndarray  # (N, 4) real obstacles
    start: np.ndarray  # (2,) m
    target: np.ndarray  # (2,) m
    heading: float  # rad, initial heading
    velocities: np.ndarray  # (N, 2) m/s, zero for static obstacles
    grid: Grid | None = None  # the feasibility grid, reused for the optimal path
    occ: np.ndarray | None = None  # its occupancy (obstacles inflated by the vehicle radius)


@dataclass(frozen=True)
class Grid:
    """A window of square cells over the world: origin (m), cell size (m), shape (rows, cols)."""

    x0: float
    y0: float
    res: float
    rows: int
    cols: int

    @classmethod
    def around(cls, points: np.ndarray, pad: float, size: float, res: float) -> Grid:
        """The window covering ``points`` (K, 2) plus ``pad`` metres, clipped to the world."""
        lo = np.clip(points.min(axis=0) - pad, 0.0, size)
        hi = np.clip(points.max(axis=0) + pad, 0.0, size)
        cols, rows = np.maximum(np.ceil((hi - lo) / res).astype(int), 1)
        return cls(float(lo[0]), float(lo[1]), res, int(rows), int(cols))

    def cell(self, p: np.ndarray) -> tuple[int, int] | None:
        """(row, col) of the cell containing p, or None outside the window."""
        col, row = int((p[0] - self.x0) // self.res), int((p[1] - self.y0) // self.res)
        if 0 <= row < self.rows and 0 <= col < self.cols:
            return row, col
        return None

    def centre(self, row: int, col: int) -> np.ndarray:
        return np.array([self.x0 + (col + 0.5) * self.res, self.y0 + (row + 0.5) * self.res])


def occupancy(boxes: np.ndarray, inflate: float, grid: Grid) -> np.ndarray:
    """Boolean grid (rows = y, cols = x) of cells whose centre lies in a box grown by
    ``inflate`` on every side.

    The grown box keeps square corners, a superset of the exact rounded inflation, so a
    route found on this grid is clear by at least ``inflate``. Filled with a 2-D difference
    array and two cumulative sums: no Python loop over boxes (this runs at every reset).
    """
    res = grid.res
    if len(boxes) == 0:
        return np.zeros((grid.rows, grid.cols), dtype=bool)
    # First and one-past-last cell whose centre x0 + (i + 0.5) res lies inside [lo, hi].
    c0 = np.ceil((boxes[:, 0] - inflate - grid.x0) / res - 0.5).astype(int).clip(0, grid.cols)
    c1 = (np.floor((boxes[:, 2] + inflate - grid.x0) / res - 0.5).astype(int) + 1).clip(
        0, grid.cols)
    r0 = np.ceil((boxes[:, 1] - inflate - grid.y0) / res - 0.5).astype(int).clip(0, grid.rows)
    r1 = (np.floor((boxes[:, 3] + inflate - grid.y0) / res - 0.5).astype(int) + 1).clip(
        0, grid.rows)
    ok = (c1 > c0) & (r1 > r0)
    c0, c1, r0, r1 = c0[ok], c1[ok], r0[ok], r1[ok]
    diff = np.zeros((grid.rows + 1, grid.cols + 1), dtype=np.int32)
    np.add.at(diff, (r0, c0), 1)
    np.add.at(diff, (r0, c1), -1)
    np.add.at(diff, (r1, c0), -1)
    np.add.at(diff, (r1, c1), 1)
    return diff.cumsum(axis=0).cumsum(axis=1)[: grid.rows, : grid.cols] > 0


def path_grid(boxes: np.ndarray, start: np.ndarray, target: np.ndarray, pad: float,
              size: float, res: float) -> Grid:
    """The window that holds start, target and every obstacle, plus ``pad`` metres."""
    pts = np.concatenate([np.reshape(start, (1, 2)), np.reshape(target, (1, 2)),
                          boxes[:, :2], boxes[:, 2:]])
    return Grid.around(pts, pad, size, res)


def connected(occ: np.ndarray, a: tuple[int, int] | None, b: tuple[int, int] | None) -> bool:
    """Whether free cells a and b are 8-connected through free cells."""
    if a is None or b is None or occ[a] or occ[b]:
        return False
    labels, _ = ndimage.label(~occ, structure=np.ones((3, 3), dtype=int))
    return bool(labels[a] == labels[b])


PATH_PAD = 5.0  # m, free margin of the path window beyond the outermost obstacle


def sample_layout(rng: np.random.Generator, cfg: WorldConfig, inflate: float) -> Layout:
    """Sample obstacles, start and target (Eq. 1 sizes) with a feasible route between them.

    Feasibility: start and target are 8-connected on the occupancy grid of the obstacles
    inflated by ``inflate`` (the vehicle radius). Infeasible layouts are resampled.
    """
    W, m = cfg.world_size, cfg.margin
    for _ in range(1000):
        start = rng.uniform(m, W - m, size=2)
        dist = rng.uniform(cfg.start_target_min, cfg.start_target_max)
        ang = rng.uniform(-math.pi, math.pi)
        target = start + dist * np.array([math.cos(ang), math.sin(ang)])
        heading = float(rng.uniform(-math.pi, math.pi))
        boxes = _sample_obstacles(rng, cfg, start, target)
        if not (m <= target[0] <= W - m and m <= target[1] <= W - m):
            continue
        grid = path_grid(boxes, start, target, PATH_PAD, W, cfg.grid_resolution)
        occ = occupancy(boxes, inflate, grid)
        if not connected(occ, grid.cell(start), grid.cell(target)):
            continue
        vel = np.zeros((len(boxes), 2))
        if cfg.n_moving:
            a = rng.uniform(-math.pi, math.pi, size=cfg.n_moving)
            vel[: cfg.n_moving] = cfg.moving_speed * np.stack(cos_sin(a), axis=1)
        return Layout(boxes, start, target, heading, vel, grid, occ)
    raise RuntimeError("could not sample a feasible layout in 1000 tries; lower n_obstacles")


def _sample_obstacles(
    rng: np.random.Generator, cfg: WorldConfig, start: np.ndarray, target: np.ndarray
) -> np.ndarray:
    """Obstacles with sides U(S_min, S_max) (Eq. 1), clear of start and target."""
    n = cfg.n_obstacles
    if n == 0:
        return EMPTY_BOXES.copy()
    k = 4 * n + 16  # oversample, then keep the first n that respect the clearance
    sides = rng.uniform(cfg.obstacle_min, cfg.obstacle_max, size=(k, 2))
    if cfg.obstacle_placement == "uniform":
        centres = rng.uniform(0.0, cfg.world_size, size=(k, 2))
    else:
        d = target - start
        length = norm(d)
        u, perp = d / length, np.array([-d[1], d[0]]) / length
        along = rng.uniform(0.0, length, size=(k, 1))
        across = rng.uniform(-cfg.corridor_halfwidth, cfg.corridor_halfwidth, size=(k, 1))
        centres = start + along * u + across * perp
    boxes = np.concatenate([centres - sides / 2, centres + sides / 2], axis=1)
    ok = (box_distance(start[0], start[1], boxes) > cfg.clearance) & (
        box_distance(target[0], target[1], boxes) > cfg.clearance
    )
    return boxes[ok][:n].copy()


class GridPath:
    """Shortest paths to the target on an occupancy grid (8-connected Dijkstra).

    Built once per episode from the real obstacles; ``ahead(p, s)`` walks the optimal path
    from p towards the target for s metres. This is the attacker's "optimal path". Outside
    the window, or inside an inflated obstacle, the straight line to the target stands in.
    """

    def __init__(self, occ: np.ndarray, grid: Grid, target: np.ndarray) -> None:
        self.grid, self.target = grid, np.asarray(target, dtype=float)
        rows_n, cols_n = occ.shape
        free = ~occ.ravel()
        idx = np.arange(rows_n * cols_n).reshape(rows_n, cols_n)
        src, dst, wts = [], [], []
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            a = idx[: rows_n - dr, max(0, -dc): cols_n - max(0, dc)]
            b = idx[dr:, max(0, dc): cols_n - max(0, -dc) or None]
            a, b = a.ravel(), b.ravel()
            ok = free[a] & free[b]
            src.append(a[ok])
            dst.append(b[ok])
            wts.append(np.full(int(ok.sum()), grid.res * math.hypot(dr, dc)))
        n = rows_n * cols_n
        g = csr_matrix((np.concatenate(wts), (np.concatenate(src), np.concatenate(dst))),
                       shape=(n, n))
        goal = grid.cell(self.target)
        if goal is None or occ[goal]:
            self.dist, self.pred = np.full(n, np.inf), np.full(n, -9999)
        else:
            self.dist, self.pred = dijkstra(g, directed=False, indices=goal[0] * cols_n + goal[1],
                                            return_predecessors=True)

    def _index(self, p: np.ndarray) -> int | None:
        cell = self.grid.cell(p)
        if cell is None:
            return None
        i = cell[0] * self.grid.cols + cell[1]
        return i if math.isfinite(self.dist[i]) else None

    def ahead(self, p: np.ndarray, s: float) -> tuple[np.ndarray, float]:
        """Point s metres ahead of p on its optimal path, and the remaining path length."""
        i = self._index(p)
        if i is None:
            d = self.target - p
            length = norm(d)
            if length <= s or length == 0.0:
                return self.target.copy(), length
            return p + d * (s / length), length
        remaining = float(self.dist[i])
        goal_d, dist, pred = remaining - s, self.dist, self.pred
        while pred[i] >= 0 and dist[i] > goal_d:
            i = pred[i]
        r, c = divmod(int(i), self.grid.cols)
        return self.grid.centre(r, c), remaining

    def walk(self, p: np.ndarray, s_max: float) -> tuple[np.ndarray, np.ndarray]:
        """The optimal path's grid cells from p for up to ``s_max`` m: centres (P, 2) and
        their path distance from p (m), nearest first; empty where p has no grid path."""
        i = self._index(p)
        if i is None:
            return np.zeros((0, 2)), np.zeros(0)
        start, dist, pred, cols = float(self.dist[i]), self.dist, self.pred, self.grid.cols
        cells = []
        while pred[i] >= 0 and start - dist[i] < s_max:
            i = pred[i]
            cells.append(int(i))
        idx = np.array(cells, dtype=int)
        g = self.grid
        centres = np.stack([g.x0 + (idx % cols + 0.5) * g.res,
                            g.y0 + (idx // cols + 0.5) * g.res], axis=1)
        return centres, start - dist[idx]

    def length_from(self, p: np.ndarray) -> float:
        """Optimal path length (m) from p to the target; inf if p has no grid path."""
        i = self._index(p)
        return math.inf if i is None else float(self.dist[i])
