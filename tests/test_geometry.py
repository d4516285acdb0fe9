"""The one home of geometry and vehicle arithmetic: its kernels against brute force, and
the vectorized vehicle model against the scalar one the env steps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.env import vehicle as veh
from bench.env.config import VehicleConfig
from bench.geometry import (
    box_distance,
    cumulative_length,
    max_deviation,
    path_length,
    planning_boxes,
)

BOXES = np.array([[0.0, 0.0, 1.0, 1.0], [3.0, -1.0, 4.0, 2.0], [-2.0, 2.0, -1.0, 5.0]])


def _brute_distance(x: float, y: float, box: np.ndarray) -> float:
    xs = np.linspace(box[0], box[2], 401)
    ys = np.linspace(box[1], box[3], 401)
    if box[0] <= x <= box[2] and box[1] <= y <= box[3]:
        return 0.0
    edge = np.concatenate([np.stack([xs, np.full_like(xs, box[1])], 1),
                           np.stack([xs, np.full_like(xs, box[3])], 1),
                           np.stack([np.full_like(ys, box[0]), ys], 1),
                           np.stack([np.full_like(ys, box[2]), ys], 1)])
    return float(np.min(np.hypot(edge[:, 0] - x, edge[:, 1] - y)))


def test_box_distance_scalar_and_broadcast_match_brute_force():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-4, 6, size=(30, 2))
    grid = box_distance(pts[:, 0, None], pts[:, 1, None], BOXES)  # (30, 3)
    for i, (x, y) in enumerate(pts):
        one = box_distance(x, y, BOXES)
        np.testing.assert_array_equal(one, grid[i])
        for k, b in enumerate(BOXES):
            assert one[k] == pytest.approx(_brute_distance(x, y, b), abs=0.01)


def test_path_length_cumulative_and_deviation():
    path = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 10.0]])
    assert path_length(path) == 11.0
    np.testing.assert_array_equal(cumulative_length(path), [0.0, 5.0, 11.0])
    assert path_length(path[:1]) == 0.0
    ref = np.array([[0.0, 0.0], [0.0, 10.0]])
    assert max_deviation(path, ref) == pytest.approx(5.0)  # (3, 4) to the point (0, 0)
    assert math.isnan(max_deviation(path[:0], ref))


def test_planning_boxes_keep_max_norm_gap():
    out = planning_boxes(BOXES, 2.0, 0.5, inflation=5.0, eps=0.05)
    gaps = box_distance(2.0, 0.5, out)
    assert np.all(gaps > 0)  # the vehicle is never swallowed


def test_vectorized_vehicle_model_agrees_with_the_scalar_one():
    cfg = VehicleConfig()
    rng = np.random.default_rng(1)
    cmds = rng.uniform(-1.2, 1.2, size=(50, 2))  # out-of-range inputs are clipped by both
    s = veh.VehicleState(10.0, 20.0, 0.3, 0.5, 0.1)
    x, y, h, v, w = (np.full(len(cmds), a) for a in (s.x, s.y, s.heading, s.speed, s.omega))
    for _ in range(5):
        x, y, h, v, w = veh.step_arrays(x, y, h, v, w, cmds[:, 0], cmds[:, 1], cfg)
    for k, (t, st) in enumerate(cmds):
        one = s
        for _ in range(5):
            one = veh.step(one, float(t), float(st), cfg)
        assert (x[k], y[k], v[k], w[k]) == pytest.approx((one.x, one.y, one.speed, one.omega),
                                                         abs=1e-12)
        assert veh.wrap_angle(float(h[k])) == pytest.approx(one.heading, abs=1e-12)


def test_speed_arithmetic():
    cfg = VehicleConfig()
    assert veh.next_speed(0.5, 1.0, cfg) == pytest.approx(0.5 + cfg.a_max * cfg.dt)
    assert veh.next_speed(0.9, 1.0, cfg) == cfg.v_max and veh.next_speed(0.3, -1, cfg) == cfg.v_min
    t = veh.throttle_for(0.7, 0.5, cfg)
    assert veh.next_speed(0.5, t, cfg) == pytest.approx(0.7)
    assert veh.throttle_for(5.0, 0.3, cfg) == 1.0


def _march(x: float, y: float, a: float, boxes: np.ndarray, max_range: float,
           step: float = 0.002) -> float:
    """Brute force: walk along the ray until a point lies in a (closed) box."""
    t = np.arange(0.0, max_range + step, step)
    px, py = (x + t * math.cos(a))[:, None], (y + t * math.sin(a))[:, None]
    hit = ((boxes[:, 0] <= px) & (px <= boxes[:, 2]) & (boxes[:, 1] <= py)
           & (py <= boxes[:, 3])).any(axis=1)
    return float(t[hit.argmax()]) if hit.any() else max_range


def test_ray_cast_matches_a_brute_force_march():
    from bench.geometry import ray_cast

    rng = np.random.default_rng(3)
    for _ in range(4):
        c = rng.uniform(-8, 8, size=(6, 2))
        s = rng.uniform(0.5, 3.0, size=(6, 2))
        boxes = np.concatenate([c - s / 2, c + s / 2], axis=1)
        x, y = rng.uniform(-1, 1, size=2)
        angles = 0.3 + 2 * math.pi * np.arange(36) / 36
        angles = np.concatenate([angles, [0.0, math.pi / 2, math.pi, -math.pi / 2]])  # axis rays
        got = ray_cast(x, y, angles, boxes, 10.0)
        want = [_march(x, y, a, boxes, 10.0) for a in angles]
        np.testing.assert_allclose(got, want, atol=0.005)
    inside = ray_cast(0.0, 0.0, np.array([0.0, 1.0]), np.array([[-1.0, -1.0, 1.0, 1.0]]), 10.0)
    np.testing.assert_array_equal(inside, [0.0, 0.0])
