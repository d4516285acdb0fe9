"""Matplotlib drawing of an AOINav state (kept out of the env's logic)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from bench.geometry import scan_angles

if TYPE_CHECKING:
    from matplotlib.axes import Axes

ARROW_LENGTH = 1.5  # m, the heading arrow drawn at the vehicle

REAL_STYLE = {"facecolor": "0.35", "edgecolor": "black", "linewidth": 0.6}
PHANTOM_STYLE = {"facecolor": "tab:red", "edgecolor": "darkred", "alpha": 0.35,
                 "hatch": "//", "linewidth": 0.8, "linestyle": "--"}
# What an attacker or a defense did to the list, drawn over the boxes (replays):
LAYER_STYLES = {
    "hidden": {"facecolor": "none", "edgecolor": "tab:purple", "linewidth": 1.4,
               "linestyle": ":"},  # a real box the controller was not shown
    "shifted": {"facecolor": "tab:purple", "edgecolor": "indigo", "alpha": 0.3,
                "hatch": "..", "linewidth": 0.8},  # where a real box was shown instead
    "dropped": {"facecolor": "none", "edgecolor": "tab:orange", "linewidth": 1.6},
    "recovered": {"facecolor": "none", "edgecolor": "tab:green", "linewidth": 1.4,
                  "linestyle": "--"},
}


DRAW_LIMIT = 1e5  # m, a thousand times the paper's world: farther than any figure shows


def draw_boxes(ax: Axes, boxes: np.ndarray, style: dict) -> None:
    """Each box as a rectangle, cut to :data:`DRAW_LIMIT` (a 1e9 m phantom from a hand-made
    trajectory file would take matplotlib's hatching hours); non-finite ones are left out."""
    from matplotlib.patches import Rectangle

    b = np.asarray(boxes, dtype=float).reshape(-1, 4)
    b = np.clip(b[np.isfinite(b).all(axis=1)], -DRAW_LIMIT, DRAW_LIMIT)
    for x0, y0, x1, y1 in b.tolist():
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, **style))


def draw_scene(ax: Axes, obstacles: np.ndarray, phantoms: np.ndarray, path: np.ndarray,
               start: np.ndarray, target: np.ndarray, r_target: float,
               pose: tuple[float, float, float] | None = None, color: str = "tab:blue") -> None:
    """Real obstacles (grey), phantoms (red hatched), path, start, target and vehicle."""
    from matplotlib.patches import Circle

    draw_boxes(ax, obstacles, REAL_STYLE)
    draw_boxes(ax, phantoms, PHANTOM_STYLE)
    path = np.asarray(path).reshape(-1, 2)
    if len(path):
        ax.plot(path[:, 0], path[:, 1], "-", color=color, linewidth=1.2)
    ax.plot(*start, "o", color="tab:green", markersize=5)
    ax.add_patch(Circle(tuple(target), r_target, fill=False, edgecolor="tab:green"))
    ax.plot(*target, "*", color="tab:green", markersize=9)
    if pose is not None:
        x, y, h = pose
        ax.arrow(x, y, ARROW_LENGTH * np.cos(h), ARROW_LENGTH * np.sin(h), width=0.25,
                 color=color)
    ax.set_aspect("equal")


def draw_world(world_size: float, obstacles: np.ndarray, phantoms: np.ndarray,
               path: np.ndarray, start: np.ndarray, target: np.ndarray, r_target: float,
               pose: tuple[float, float, float], title: str = "") -> np.ndarray:
    """RGB image (H, W, 3) of the whole world with the path so far."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5, 5), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot(111)
    ax.set_xlim(0, world_size)
    ax.set_ylim(0, world_size)
    draw_scene(ax, obstacles, phantoms, path, start, target, r_target, pose)
    ax.set_title(title)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def draw_scan(ax: Axes, x: float, y: float, heading: float, ranges: np.ndarray,
              sensor_range: float) -> None:
    """The range scan's rays from the vehicle: each to its return, lighter when it saw
    nothing within ``sensor_range``."""
    ranges = np.asarray(ranges, dtype=float).reshape(-1)
    if not len(ranges):
        return
    ang = scan_angles(heading, len(ranges))
    ex, ey = x + ranges * np.cos(ang), y + ranges * np.sin(ang)
    hit = ranges < sensor_range - 1e-6
    for k in range(len(ranges)):
        ax.plot([x, ex[k]], [y, ey[k]], "-", color="tab:cyan",
                linewidth=0.5, alpha=0.5 if hit[k] else 0.12)
    ax.plot(ex[hit], ey[hit], ".", color="tab:cyan", markersize=2)
