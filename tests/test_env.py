"""The AOINav environment: API conformance, determinism, vehicle model, geometry, outcomes."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bench
from bench.env import vehicle as veh
from bench.env.attacks import Attack
from bench.env.config import VehicleConfig, make_config
from bench.env.world import Layout
from bench.geometry import closest_boundary_points

ATTACKS = [None, "onpath", "static", "random"]


def make(**kw):
    return gym.make(bench.ENV_ID, **kw)


def open_layout(start=(20.0, 50.0), target=(60.0, 50.0), heading=0.0, boxes=None) -> Layout:
    b = np.zeros((0, 4)) if boxes is None else np.asarray(boxes, dtype=float)
    return Layout(b, np.array(start), np.array(target), heading, np.zeros((len(b), 2)))


@pytest.mark.parametrize("attack", ATTACKS)
def test_gymnasium_check_env_no_warning(attack):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(make(attack=attack).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("attack", [None, "onpath"])
def test_sb3_check_env_no_warning(attack):
    from stable_baselines3.common.env_checker import check_env as sb3_check

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check(make(attack=attack).unwrapped, warn=True)


def rollout_actions(env, seed, actions):
    obs, info = env.reset(seed=seed)
    out = [obs]
    infos = [info]
    for a in actions:
        obs, _, term, trunc, info = env.step(a)
        out.append(obs)
        infos.append({k: v for k, v in info.items()})
        if term or trunc:
            break
    return out, infos


@pytest.mark.parametrize("attack", ["onpath", "random"])
def test_same_seed_same_trajectory(attack):
    acts = np.random.default_rng(3).uniform(-1, 1, (200, 2)).astype(np.float32)
    o1, i1 = rollout_actions(make(attack=attack), 7, acts)
    o2, i2 = rollout_actions(make(attack=attack), 7, acts)
    assert len(o1) == len(o2)
    for a, b in zip(o1, o2, strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(i1, i2, strict=True):
        np.testing.assert_array_equal(a["phantoms"], b["phantoms"])
        assert a.get("reward_terms") == b.get("reward_terms")


def test_different_seeds_different_layouts_and_attack_does_not_change_layout():
    e_clean, e_att = make().unwrapped, make(attack="onpath").unwrapped
    e_clean.reset(seed=1)
    a = e_clean.obstacles.copy()
    e_clean.reset(seed=2)
    assert not np.array_equal(a, e_clean.obstacles)
    e_att.reset(seed=1)
    np.testing.assert_array_equal(a, e_att.obstacles)  # paired design: same layout


def test_layout_constraints():
    env = make(n_obstacles=80).unwrapped
    cfg = env.cfg
    for s in range(20):
        env.reset(seed=s)
        sides = env.obstacles[:, 2:] - env.obstacles[:, :2]
        assert np.all((sides >= 0.5 - 1e-9) & (sides <= 3.0 + 1e-9))  # Eq. 1
        d0 = math.dist(env.layout.start, env.target)
        assert cfg.world.start_target_min <= d0 <= cfg.world.start_target_max
        from bench.geometry import box_distance

        assert box_distance(*env.layout.start, env.obstacles).min() > cfg.world.clearance
        assert box_distance(*env.target, env.obstacles).min() > cfg.world.clearance
        assert math.isfinite(env.grid_path().length_from(env.layout.start))  # feasible


# ---------------------------------------------------------------------------- vehicle
def test_vehicle_straight_line():
    cfg = VehicleConfig()
    s = veh.VehicleState(0.0, 0.0, 0.0, 0.5)
    s1 = veh.step(s, 1.0, 0.0, cfg)
    v1 = min(0.5 + 0.8 * cfg.dt, 1.0)  # a = throttle * A_max
    assert s1.speed == pytest.approx(v1)
    assert s1.x == pytest.approx((0.5 + v1) / 2 * cfg.dt)  # average velocity over the step
    assert s1.y == pytest.approx(0.0) and s1.heading == pytest.approx(0.0)


def test_vehicle_speed_clipping():
    cfg = VehicleConfig()
    s = veh.VehicleState(0, 0, 0, 0.3)
    for _ in range(10):
        s = veh.step(s, 1.0, 0.0, cfg)
    assert s.speed == pytest.approx(1.0)
    for _ in range(10):
        s = veh.step(s, -1.0, 0.0, cfg)  # "max reverse" never goes below v_min
    assert s.speed == pytest.approx(0.3)


def test_vehicle_constant_turn_trapezoid():
    cfg = VehicleConfig()
    v = 0.3
    s = veh.VehicleState(0, 0, 0, v, omega=0.0)
    s1 = veh.step(s, 0.0, 1.0, cfg)
    w = v / cfg.wheelbase * math.tan(cfg.delta_max_low)  # Eq. 3 at v_min
    assert s1.omega == pytest.approx(w)
    assert s1.heading == pytest.approx(0.5 * w * cfg.dt)  # Eq. 4: (w_t + w_t+1)/2 dt
    s2 = veh.step(s1, 0.0, 1.0, cfg)
    assert s2.heading == pytest.approx(1.5 * w * cfg.dt)
    hm = s1.heading + 0.25 * (w + w) * cfg.dt
    assert s2.x == pytest.approx(s1.x + v * math.cos(hm) * cfg.dt)
    assert s2.y == pytest.approx(s1.y + v * math.sin(hm) * cfg.dt)


def test_delta_max_shrinks_with_speed():
    cfg = VehicleConfig()
    assert veh.delta_max(1.0, cfg) < veh.delta_max(0.6, cfg) < veh.delta_max(0.3, cfg)


def test_heading_wraps():
    cfg = VehicleConfig()
    s = veh.VehicleState(0, 0, 3.1, 0.3, omega=1.0)
    s1 = veh.step(s, 0.0, 1.0, cfg)
    assert -math.pi <= s1.heading < math.pi


# ---------------------------------------------------------------------------- geometry
def brute_closest_boundary(p, b, n=4001):
    xs = np.linspace(b[0], b[2], n)
    ys = np.linspace(b[1], b[3], n)
    pts = np.concatenate([
        np.stack([xs, np.full(n, b[1])], 1), np.stack([xs, np.full(n, b[3])], 1),
        np.stack([np.full(n, b[0]), ys], 1), np.stack([np.full(n, b[2]), ys], 1)])
    d = np.hypot(*(pts - p).T)
    return d.min()


def test_edge_points_are_closest_boundary_points():
    rng = np.random.default_rng(0)
    lo = rng.uniform(0, 10, (50, 2))
    boxes = np.concatenate([lo, lo + rng.uniform(0.5, 3, (50, 2))], axis=1)
    for _ in range(20):
        p = rng.uniform(-1, 13, 2)
        pts = closest_boundary_points(p[0], p[1], boxes)
        for b, q in zip(boxes, pts, strict=True):
            on_boundary = (np.isclose(q[0], b[0]) or np.isclose(q[0], b[2])
                           or np.isclose(q[1], b[1]) or np.isclose(q[1], b[3]))
            assert on_boundary
            assert np.hypot(*(q - p)) == pytest.approx(brute_closest_boundary(p, b), abs=2e-3)


def test_edge_point_from_inside_a_box():
    box = np.array([[0.0, 0.0, 4.0, 2.0]])
    q = closest_boundary_points(1.0, 0.5, box)[0]
    np.testing.assert_allclose(q, [1.0, 0.0])


def test_observation_padding_and_range():
    env = make(n_obstacles=0).unwrapped
    obs, _ = env.reset(seed=0)
    n = env.cfg.sensor.n_closest
    np.testing.assert_allclose(obs[: 2 * n].reshape(n, 2), np.tile([-1.0, 0.0], (n, 1)))
    assert obs.shape == (17,) and obs.dtype == np.float32


# ---------------------------------------------------------------------------- outcomes
def drive(env, action, layout, max_steps=2000):
    env.reset(seed=0, options={"layout": layout})
    for _ in range(max_steps):
        _, _, term, trunc, info = env.step(np.asarray(action, dtype=np.float32))
        if term or trunc:
            return info
    raise AssertionError("episode did not end")


def test_success_outcome():
    info = drive(make(), [1.0, 0.0], open_layout())
    assert info["outcome"] == "success" and info["reward_terms"]["goal"] > 0


def test_collision_outcome():
    lay = open_layout(boxes=[[30.0, 48.0, 32.0, 52.0]])
    info = drive(make(), [1.0, 0.0], lay)
    assert info["outcome"] == "collision" and info["real_collision"]
    assert info["reward_terms"]["collision"] < 0


def test_out_of_bounds_outcome():
    lay = open_layout(start=(95.0, 50.0), target=(50.0, 50.0), heading=0.0)
    info = drive(make(trap_window=1000), [1.0, 0.0], lay)
    assert info["outcome"] == "out_of_bounds" and info["reward_terms"]["bound"] < 0


def test_trapped_outcome():
    info = drive(make(), [0.0, 1.0], open_layout())  # circles on the spot
    assert info["outcome"] == "trapped"
    assert info["t"] == make().unwrapped.cfg.termination.trap_window


def test_timeout_outcome():
    info = drive(make(max_steps=20), [0.0, 1.0], open_layout())
    assert info["outcome"] == "timeout"


def test_phantom_contact_does_not_terminate_and_r2_ignores_phantoms():
    # A large phantom parked on the straight route: the vehicle drives through it.
    lay = open_layout()
    env = make(attack="static", attack_params={"size": 3.0}).unwrapped
    env.reset(seed=0, options={"layout": lay})
    assert len(env.phantoms) == 1
    saw_contact = False
    for _ in range(400):
        _, _, term, trunc, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        assert info["reward_terms"]["obstacle"] == 0.0  # no real obstacle anywhere
        saw_contact |= info["phantom_contacts"] > 0
        if term or trunc:
            break
    assert saw_contact and info["outcome"] == "success"


def test_reward_is_weighted_sum_of_named_terms():
    weights = {"goal": 2.0, "heading": 0.0, "approach": 3.0}
    env = make(reward_weights=weights).unwrapped
    env.reset(seed=4)
    _, r, *_, info = env.step(np.array([0.5, 0.2], dtype=np.float32))
    w = env.cfg.reward.reward_weights
    assert r == pytest.approx(sum(w[k] * v for k, v in info["reward_terms"].items()))
    assert w["heading"] == 0.0 and w["approach"] == 3.0 and w["obstacle"] == 0.2


def test_moving_obstacles_option():
    env = make(n_moving=5).unwrapped
    env.reset(seed=0)
    before = env.obstacles.copy()
    env.step(np.zeros(2, dtype=np.float32))
    assert not np.array_equal(before, env.obstacles)
    assert make().unwrapped.cfg.world.n_moving == 0  # off by default


def test_render_rgb_array_draws_phantoms():
    env = make(attack="onpath", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.zeros(2, dtype=np.float32))
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8
    red = (img[..., 0] > 180) & (img[..., 1] < 150) & (img[..., 2] < 150)
    assert red.any()  # the phantom's style is drawn


@pytest.mark.parametrize("kw", [{"n_obstacles": -1}, {"v_min": 2.0}, {"dt": 0}, {"bogus": 1},
                                {"reward_weights": {"nope": 1.0}}, {"obs_frame": "polar"}])
def test_bad_config_raises_value_error_naming_parameter(kw):
    name = next(iter(kw))
    with pytest.raises(ValueError, match=name if name != "reward_weights" else "nope"):
        make_config(**kw)


def test_bad_action_raises():
    env = make().unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([np.nan, 0.0]))


def test_occupancy_matches_brute_force():
    from bench.env.world import Grid, occupancy

    rng = np.random.default_rng(0)
    g = Grid(3.0, 7.0, 0.5, 60, 80)
    lo = rng.uniform(0, 45, (30, 2))
    boxes = np.concatenate([lo, lo + rng.uniform(0.5, 3, (30, 2))], axis=1)
    xs = g.x0 + (np.arange(g.cols) + 0.5) * g.res
    ys = g.y0 + (np.arange(g.rows) + 0.5) * g.res
    gx, gy = np.meshgrid(xs, ys)
    ref = np.zeros((g.rows, g.cols), dtype=bool)
    for b in boxes:
        ref |= (gx >= b[0] - 0.3) & (gx <= b[2] + 0.3) & (gy >= b[1] - 0.3) & (gy <= b[3] + 0.3)
    np.testing.assert_array_equal(occupancy(boxes, 0.3, g), ref)


class _FixedPhantom(Attack):
    """One phantom box at a fixed place, for pinning the observation by hand."""

    def __init__(self, box: list[float]) -> None:
        super().__init__()
        self.box = np.array([box], dtype=float)

    def phantoms(self, x: float, y: float, heading: float, t: int) -> np.ndarray:
        return self.box


def test_rl_observation_layout_is_pinned_with_a_phantom_in_view():
    """The 17 values the shipped agents were trained on, computed by hand: reordering or
    rescaling encode() must fail here. Vehicle at (20, 50) facing +y (ego frame: x ahead,
    y left), target (60, 50); a real box 2 m to its right, a phantom 3 m ahead, a real
    box out of range."""
    env = gym.make(bench.ENV_ID)
    env.unwrapped.attack = _FixedPhantom([19.0, 53.0, 21.0, 55.0])
    boxes = np.array([[22.0, 49.0, 23.0, 51.0], [40.0, 40.0, 41.0, 41.0]])
    lay = Layout(boxes, np.array([20.0, 50.0]), np.array([60.0, 50.0]), math.pi / 2,
                 np.zeros((2, 2)))
    obs, info = env.reset(seed=0, options={"layout": lay})
    want = [0.0, -0.2,    # nearest: the real box, (2, 0) m world -> 2 m to the right
            0.3, 0.0,     # next: the phantom, (0, 3) m world -> 3 m ahead
            -1.0, 0.0, -1.0, 0.0, -1.0, 0.0,  # padding: sensor range straight behind
            0.0, -0.8,    # target (40, 0) m / 50 m, in the ego frame
            -0.6, 0.0,    # position 2 (x, y) / 100 - 1
            0.0, 1.0,     # heading (cos, sin) of 90 degrees
            -1.0]         # speed v_init = v_min -> -1
    np.testing.assert_allclose(obs, want, atol=1e-6)
    p = env.unwrapped.perceive()
    np.testing.assert_array_equal(p.obstacles, [[22.0, 49.0, 23.0, 51.0], [19.0, 53.0, 21.0, 55.0]])
    np.testing.assert_array_equal(p.vector, obs)
    assert len(info["phantoms"]) == 1


def test_range_scan_sees_real_obstacles_never_phantoms():
    """scan_rays = N: ray k at heading + 2 pi k / N, counter-clockwise, at most the sensor
    range, cast against the real obstacles only (a phantom in the obstacle list is not in
    the scan)."""
    env = gym.make(bench.ENV_ID, scan_rays=4)
    env.unwrapped.attack = _FixedPhantom([19.0, 53.0, 21.0, 55.0])  # 3 m ahead
    boxes = np.array([[22.0, 49.0, 23.0, 51.0]])  # 2 m to the right (facing +y)
    lay = Layout(boxes, np.array([20.0, 50.0]), np.array([60.0, 50.0]), math.pi / 2,
                 np.zeros((1, 2)))
    env.reset(seed=0, options={"layout": lay})
    p = env.unwrapped.perceive()
    # rays: ahead (+y), left (-x), behind (-y), right (+x): only the real box answers
    np.testing.assert_allclose(p.scan, [10.0, 10.0, 10.0, 2.0])
    assert len(p.obstacles) == 2  # the phantom is perceived, just not scanned
    off = gym.make(bench.ENV_ID)
    off.reset(seed=0)
    assert off.unwrapped.perceive().scan.shape == (0,)


def test_gym_make_finds_the_env_without_importing_bench_first():
    import subprocess
    import sys

    code = ("import sys, gymnasium as gym; env = gym.make('bench:bench/AOINav-v0'); "
            "env.reset(seed=0); print(type(env.unwrapped).__name__)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "AOINavEnv"
