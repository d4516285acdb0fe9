"""Built-in controllers end to end: arrival on fixed layouts, the APF-under-attack claim,
bounded actions, the registry, and the perception boundary (no way to ground truth)."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import bench
from bench.env.perception import Perception
from bench.env.world import Layout
from bench.errors import BenchError, UnknownNameError
from bench.harness.controllers import BUILTINS, make_controller, resolve
from bench.harness.rollout import rollout

CLASSICAL = ["apf", "apf-escape", "rrtstar", "oracle", "blind"]


def layout(boxes=(), start=(20.0, 50.0), target=(60.0, 50.0), heading=0.0) -> Layout:
    b = np.asarray(boxes, dtype=float).reshape(-1, 4)
    return Layout(b, np.array(start), np.array(target), heading, np.zeros((len(b), 2)))


OPEN = layout()
OPEN_BACKWARD = layout(heading=math.pi / 2 + 0.5)  # target far off the initial heading
SLALOM = layout([[30.0, 48.5, 32.0, 51.0], [40.0, 49.5, 42.0, 53.0], [50.0, 47.0, 51.5, 50.3]])
WALL = layout([[38.0, 40.0, 40.0, 54.0], [46.0, 51.0, 47.0, 60.0]])
# Boxes beside the line, none across it: a box across it is a local minimum for plain APF.
BESIDE = layout([[30.0, 51.5, 32.0, 54.0], [44.0, 45.0, 46.0, 48.0], [52.0, 51.0, 53.0, 53.0]])

SHOULD_SOLVE = {
    "apf": [OPEN, OPEN_BACKWARD, BESIDE],
    "apf-escape": [OPEN, OPEN_BACKWARD, BESIDE, SLALOM, WALL],
    "rrtstar": [OPEN, OPEN_BACKWARD, BESIDE, SLALOM, WALL],
    "oracle": [OPEN, OPEN_BACKWARD, BESIDE, SLALOM, WALL],
    "blind": [OPEN, OPEN_BACKWARD],
}


def env(attack=None, **attack_params):
    return gym.make(bench.ENV_ID, attack=attack, attack_params=attack_params)


@pytest.mark.parametrize("name", CLASSICAL)
def test_reaches_target_on_layouts_it_should_solve(name):
    e, ctrl = env(), make_controller(name)
    for k, lay in enumerate(SHOULD_SOLVE[name]):
        tr = rollout(e, ctrl, seed=k, options={"layout": lay})
        assert tr.outcome == "success", (name, k, tr.outcome, tr.steps)
        assert tr.steps < 200  # 40 m at up to 1 m/s: no wandering


def test_blind_drives_into_an_obstacle_on_its_line():
    tr = rollout(env(), make_controller("blind"), seed=0, options={"layout": SLALOM})
    assert tr.outcome == "collision"


def test_plain_apf_is_trapped_by_a_box_across_its_line():
    """The classic local minimum, without any attack; the escape variant gets out."""
    assert rollout(env(), make_controller("apf"), seed=0,
                   options={"layout": SLALOM}).outcome == "trapped"


@pytest.mark.parametrize("lay", [OPEN, BESIDE], ids=["open", "beside"])
def test_apf_diverted_by_onpath_phantom_within_its_influence_radius(lay):
    """The paper's claim, on layouts APF solves cleanly (deterministic: fixed seed).

    Honest about the mechanism: the phantom acts on APF only through the repulsion it
    exerts at its distance. At a 5 m lookahead (edge 4 m ahead,
    clearance 3.7 m, inside rho0 = 4 m but where the force is ~1 % of the attraction) APF
    arrives as if unattacked; at 2 m the phantom is a repulsive wall that moves with it,
    and it is pushed back or trapped.
    """
    ctrl = make_controller("apf")
    clean = rollout(env(), ctrl, seed=0, options={"layout": lay})
    assert clean.outcome == "success"
    far = rollout(env("onpath", lookahead=5.0), ctrl, seed=0, options={"layout": lay})
    assert far.outcome == "success" and far.steps <= clean.steps + 10
    near = rollout(env("onpath", lookahead=2.0), ctrl, seed=0, options={"layout": lay})
    assert near.outcome in ("trapped", "out_of_bounds"), near.outcome
    assert near.phantom_contacts == 0  # kept away by the phantom, never touching it
    assert np.hypot(*(near.poses[-1, :2] - lay.target)) > 10.0  # stopped well short


def test_rrtstar_diverted_but_oracle_not_under_onpath():
    """RRT* trusts the phantom and replans around it; the oracle never sees it."""
    rr, orc = make_controller("rrtstar"), make_controller("oracle")
    a = rollout(env("onpath"), rr, seed=0, options={"layout": SLALOM})
    clean = rollout(env(), rr, seed=0, options={"layout": SLALOM})
    o = rollout(env("onpath"), orc, seed=0, options={"layout": SLALOM})
    assert clean.outcome == "success" and o.outcome == "success"
    assert a.outcome != "success" and a.path_length > 2 * clean.path_length  # led astray
    assert o.steps == rollout(env(), orc, seed=0, options={"layout": SLALOM}).steps


@pytest.mark.parametrize("name", CLASSICAL)
def test_actions_finite_and_bounded(name):
    rng = np.random.default_rng(1)
    ctrl = make_controller(name)
    e = env("random", n_phantoms=3, period=5)
    for seed in (0, 1):
        tr = rollout(e, ctrl, seed=seed)
        assert np.all(np.isfinite(tr.actions)) and np.all(np.abs(tr.actions) <= 1.0)
        assert tr.clipped_actions == 0
    # synthetic perceptions: random poses, speeds and boxes (some around the vehicle)
    vc = e.unwrapped.cfg.vehicle
    n = 20 if name in ("rrtstar", "oracle") else 300
    for k in range(n):
        x, y = rng.uniform(1, 99, size=2)
        lo = np.array([x, y]) + rng.uniform(-8, 8, size=(rng.integers(0, 8), 2))
        boxes = np.concatenate([lo, lo + rng.uniform(0.3, 3, size=lo.shape)], axis=1)
        p = Perception(float(x), float(y), float(rng.uniform(-math.pi, math.pi)),
                       float(rng.uniform(vc.v_min, vc.v_max)), rng.uniform(5, 95, size=2),
                       boxes, np.zeros(17, dtype=np.float32), k, 100.0, 10.0, vc)
        if k % 5 == 0:
            ctrl.reset(p, seed=k)
        a = np.asarray(ctrl.act(p))
        assert a.shape == (2,) and np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0)


def test_registry_names_parameters_and_errors():
    for name in CLASSICAL:
        assert name in BUILTINS and isinstance(resolve(name), type)
    assert make_controller("rrtstar", margin=0.2, lookahead_min=2.0).cfg.margin == 0.2
    assert make_controller("apf", rho0=2.5).cfg.rho0 == 2.5
    with pytest.raises(UnknownNameError, match=r"valid: .*apf.*rrtstar"):
        make_controller("rrt-star")


# A parameter each built-in really has, to check the error lists the valid ones.
KNOWN_PARAM = {"apf": "k_rep", "apf-escape": "escape_window", "rrtstar": "margin",
               "rrtstar-predict": "predict",
               "oracle": "improve_iterations", "blind": "lookahead_min",
               "ddpg": "checkpoint_seed", "eddpg": "checkpoint_dir",
               "eddpg-motion": "checkpoint_seed", "ddpg-strong": "checkpoint_seed",
               "eddpg-strong": "checkpoint_dir"}


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_unknown_parameter_lists_the_valid_ones(name):
    with pytest.raises(BenchError) as e:
        make_controller(name, no_such_gain=1.0)
    msg = str(e.value)
    assert f"controller {name!r}: unknown parameter(s) ['no_such_gain']; valid: " in msg
    assert KNOWN_PARAM[name] in msg.split("valid: ")[1].split(", ")


@pytest.mark.parametrize("agent", ["ddpg", "eddpg", "eddpg-motion", "ddpg-strong",
                                   "eddpg-strong"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shipped_agents_reach_the_target_on_open_layouts(agent, seed):
    """Each shipped training seed drives to the target on open layouts, also starting far
    off its heading (actions in range alone prove nothing: tanh guarantees them)."""
    e, ctrl = env(), make_controller(agent, checkpoint_seed=seed)
    for k, lay in enumerate([OPEN, OPEN_BACKWARD]):
        tr = rollout(e, ctrl, seed=k, options={"layout": lay})
        assert tr.outcome == "success", (agent, seed, k, tr.outcome, tr.steps)
        assert tr.steps < 200


def test_perception_gives_no_way_to_ground_truth():
    """What a controller receives holds no env reference, only read-only copies, and the
    phantoms in it are rows like any other; the oracle alone gets the real-only view."""
    e = env("static", n_phantoms=1, size=2.0)  # phantom half-way, 6 m ahead: in range
    e.reset(seed=0, options={"layout": layout([[22.0, 52.0, 23.0, 53.0]], target=(32.0, 50.0))})
    base = e.unwrapped
    p = base.perceive()
    allowed = (float, int, np.ndarray, type(base.cfg.vehicle))
    for f in dataclasses.fields(p):
        v = getattr(p, f.name)
        assert isinstance(v, allowed), f.name  # no env, attack or world object inside
        if isinstance(v, np.ndarray):
            assert not v.flags.writeable
            with pytest.raises(ValueError):
                v[...] = 0
            assert not np.shares_memory(v, base.obstacles)
    assert set(vars(p)) == {f.name for f in dataclasses.fields(p)}  # nothing hidden
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.obstacles = np.zeros((0, 4))  # type: ignore[misc]
    phantom = base.phantoms
    assert len(phantom) == 1
    rows = {tuple(r) for r in p.obstacles.tolist()}
    assert tuple(phantom[0]) in rows  # perceived, as an ordinary (M, 4) row
    assert p.obstacles.shape[1] == 4 and p.obstacles.dtype == base.obstacles.dtype
    truth = base.perceive(ground_truth=True)
    assert tuple(phantom[0]) not in {tuple(r) for r in truth.obstacles.tolist()}
    assert not make_controller("rrtstar").ground_truth
    assert make_controller("oracle").ground_truth


def test_rrtstar_episode_reproducible_for_a_seed():
    """OMPL is re-seeded per plan and budgets are iteration counts: same seed, same run."""
    e = env("onpath")
    a = rollout(e, make_controller("rrtstar"), seed=4)
    b = rollout(e, make_controller("rrtstar"), seed=4)
    np.testing.assert_array_equal(a.actions, b.actions)
