"""Rows that are the same on every x86-64 CPU.

A recorded value that goes through numpy's CPU-dispatched vector kernels (``sin``, ``exp``,
``arctan2``/``angle``, BLAS) can differ in its last bit between a machine with AVX-512 and
one without; one such bit in a heading can become another trajectory. Two checks that
fail on either kind of machine: each recorded metric equals a scalar reference
implementation (plain ``math`` and exact rational sums), bit for bit, on trajectories that
wrap around +-pi and turn; and no call to a dispatched kernel appears in the code that
makes decisions or records values.
"""

from __future__ import annotations

import ast
import math
from fractions import Fraction
from itertools import pairwise
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import bench
from bench.env.config import VehicleConfig
from bench.geometry import path_length
from bench.harness.controllers import make_controller
from bench.harness.navmetrics import mean_curvature, nav_metrics, speed_jerk, steer_jerk
from bench.harness.rollout import rollout
from bench.harness.rows import episode_row
from bench.portable import atan2, cos_sin, hypot, wrap

ROOT = Path(__file__).resolve().parents[1]
VC = VehicleConfig()


# ------------------------------------------------------------- scalar reference implementations
def exact_sum(xs: list[float]) -> float:
    """The correctly rounded sum, by exact rational arithmetic."""
    return float(sum((Fraction(x) for x in xs), Fraction(0)))


def ref_wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def ref_length(xy: list[tuple[float, float]]) -> float:
    return exact_sum([math.sqrt((x1 - x0) * (x1 - x0) + (y1 - y0) * (y1 - y0))
                      for (x0, y0), (x1, y1) in pairwise(xy)])


def ref_mean_abs_second_difference(xs: list[float], dt: float) -> float:
    d1 = [b - a for a, b in pairwise(xs)]
    d2 = [b - a for a, b in pairwise(d1)]
    return exact_sum([abs(v) for v in d2]) / len(d2) / dt**2 if d2 else math.nan


def ref_steer_jerk(headings: list[float], dt: float) -> float:
    rates = [ref_wrap(b - a) / dt for a, b in pairwise(headings)]
    return ref_mean_abs_second_difference(rates, dt)


def ref_mean_curvature(poses: list[list[float]]) -> float:
    turn = exact_sum([abs(ref_wrap(b[2] - a[2])) for a, b in pairwise(poses)])
    length = ref_length([(p[0], p[1]) for p in poses])
    return turn / length if length > 0 else math.nan


def same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


# ------------------------------------------------------------- trajectories
def spinning(n: int = 90, seed: int = 3) -> np.ndarray:
    """Poses that turn on the spot and in arcs, crossing +-pi many times."""
    rng = np.random.default_rng(seed)
    h = np.cumsum(rng.uniform(-2.5, 2.5, n)) + 3.1  # starts next to pi, wraps both ways
    h = (h + math.pi) % (2 * math.pi) - math.pi
    step = rng.uniform(0.0, 0.6, n)
    x = np.cumsum(step * np.array([math.cos(a) for a in h])) + 20.0
    y = np.cumsum(step * np.array([math.sin(a) for a in h])) + 20.0
    return np.stack([x, y, h, rng.uniform(0.2, 1.0, n)], axis=1)


def driven(name: str, seed: int) -> np.ndarray:
    env = gym.make(bench.ENV_ID, attack="onpath")
    return rollout(env, make_controller(name), seed=seed).poses


@pytest.fixture(scope="module")
def trajectories() -> list[np.ndarray]:
    return [spinning(), spinning(7, 1), spinning(2, 5), driven("apf", 0), driven("rrtstar", 1)]


def test_every_recorded_metric_equals_its_scalar_reference_bit_for_bit(trajectories):
    for poses in trajectories:
        rows = poses.tolist()
        assert same(steer_jerk(poses[:, 2], VC.dt), ref_steer_jerk(poses[:, 2].tolist(), VC.dt))
        assert same(speed_jerk(poses[:, 3], VC.dt),
                    ref_mean_abs_second_difference(poses[:, 3].tolist(), VC.dt))
        assert same(mean_curvature(poses), ref_mean_curvature(rows))
        assert path_length(poses[:, :2]) == ref_length([(p[0], p[1]) for p in rows])
        nav = nav_metrics(poses, [np.zeros((0, 4))], "success", 10.0, VC)
        assert same(nav.steer_jerk, ref_steer_jerk(poses[:, 2].tolist(), VC.dt))
        assert same(nav.mean_curvature, ref_mean_curvature(rows))


def test_the_trajectories_exercise_wraps_and_turns(trajectories):
    """The metric test means something only if headings cross +-pi and the vehicle turns."""
    spin = trajectories[0][:, 2]
    assert (np.abs(np.diff(spin)) > math.pi).sum() >= 5  # raw differences that need a wrap
    assert all(np.abs(wrap(np.diff(p[:, 2]))).sum() > 1.0 for p in trajectories)


def test_a_row_s_distances_and_return_are_the_scalar_ones():
    env = gym.make(bench.ENV_ID, attack="onpath")
    tr = rollout(env, make_controller("rrtstar"), seed=2)
    from bench.harness.rows import RowHead

    head = RowHead("rrtstar", "paper", "onpath", 1.0, 0, 2, "none")
    row = episode_row(head, tr, shortest_path=10.0, wall_s=0.0)
    (x, y), (tx, ty) = tr.poses[-1, :2].tolist(), tr.target.tolist()
    assert row.measured.final_distance == math.sqrt((x - tx) * (x - tx) + (y - ty) * (y - ty))
    assert row.measured.path_length == ref_length([(p[0], p[1]) for p in tr.poses.tolist()])
    assert row.measured.return_ == exact_sum(np.asarray(tr.rewards, dtype=float).tolist())


def test_the_portable_helpers_are_their_scalar_definitions():
    rng = np.random.default_rng(0)
    a = rng.uniform(-20, 20, 257)
    b = rng.uniform(-20, 20, 257)
    assert wrap(a).tolist() == [ref_wrap(v) for v in a.tolist()]
    assert hypot(a, b).tolist() == [math.sqrt(u * u + v * v) for u, v in zip(a.tolist(),
                                                                            b.tolist(),
                                                                            strict=True)]
    c, s = cos_sin(a)
    assert c.tolist() == [math.cos(v) for v in a.tolist()]
    assert s.tolist() == [math.sin(v) for v in a.tolist()]
    assert atan2(a, b).tolist() == [math.atan2(u, v) for u, v in zip(a.tolist(), b.tolist(),
                                                                      strict=True)]


# ------------------------------------------------------------- no dispatched kernel in decisions
# numpy functions whose float64 kernels are picked per CPU (or that call BLAS)
DISPATCHED = {"sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "angle", "exp",
              "exp2", "expm1", "log", "log2", "log10", "log1p", "power", "float_power",
              "sinh", "cosh", "tanh", "hypot", "cbrt", "dot", "vdot", "inner", "matmul",
              "einsum", "tensordot", "norm", "unwrap"}
# what makes decisions or records values (drawing and reporting are free to use numpy)
SCOPE = [*sorted((ROOT / "bench" / "env").glob("*.py")),
         *sorted((ROOT / "bench" / "harness").glob("*.py")),
         ROOT / "bench" / "geometry.py", ROOT / "bench" / "tracking.py",
         *sorted((ROOT / "planners").glob("*.py")), *sorted((ROOT / "defenses").glob("*.py")),
         *(ROOT / "agents" / f for f in ("controller.py", "wrappers.py", "motion.py")),
         *sorted((ROOT / "examples").glob("plugin-*/bench_*/*.py"))]  # what users copy
DRAWING = {"render.py"}


def dispatched_calls(path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr in DISPATCHED:
            base = node.value
            if (isinstance(base, ast.Name) and base.id == "np") or \
                    (isinstance(base, ast.Attribute) and base.attr == "linalg"):
                found.append(f"{path.name}:{node.lineno} np.{node.attr}")
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
            found.append(f"{path.name}:{node.lineno} @")
    return found


def test_no_cpu_dispatched_numpy_kernel_in_what_makes_decisions_or_rows():
    assert len(SCOPE) > 30
    bad = [c for p in SCOPE if p.name not in DRAWING for c in dispatched_calls(p)]
    assert not bad, f"use bench.portable instead of: {bad}"


def test_the_guard_sees_a_dispatched_call(tmp_path):
    f = tmp_path / "x.py"
    f.write_text("import numpy as np\ny = np.cos(a) @ b\nz = np.linalg.norm(y)\n")
    assert sorted(dispatched_calls(f)) == ["x.py:2 @", "x.py:2 np.cos", "x.py:3 np.norm"]
