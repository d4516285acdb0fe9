"""Every numeric setting refuses what makes no sense: NaN, inf and out-of-range values in
the env config, attack and defense parameters and the training config are one-line
errors naming the setting, and an unknown parameter is one error type in every registry."""

from __future__ import annotations

import dataclasses
import math

import pytest

from agents.config import TrainConfig, load_config
from bench.env.attacks import attack_parameters, available_attacks, make_attack, resolve_attack
from bench.env.config import EnvConfig, make_config
from bench.errors import BenchError, UnknownParameterError
from bench.harness.controllers import make_controller
from bench.harness.defenses import (
    available_defenses,
    defense_parameters,
    make_defense,
    resolve_defense,
)
from bench.harness.suite import parse_suite

BAD = (math.nan, math.inf, -math.inf)
NEGATIVE_OK = {"r2_min"}  # the one env value that must be negative


def _numeric(defaults):
    return [k for k, v in defaults.items()
            if isinstance(v, int | float) and not isinstance(v, bool)]


def _one_line(excinfo, name):
    msg = str(excinfo.value)
    assert "\n" not in msg and name in msg, msg


def _env_fields():
    base = EnvConfig()
    return {f.name: getattr(getattr(base, sec), f.name)
            for sec in ("world", "vehicle", "sensor", "reward", "termination")
            for f in dataclasses.fields(getattr(base, sec))}


@pytest.mark.parametrize("name", _numeric(_env_fields()))
def test_every_numeric_env_value_refuses_nan_inf_and_the_wrong_sign(name):
    for bad in (*BAD, 1.0 if name in NEGATIVE_OK else -1.0):
        with pytest.raises(ValueError) as e:
            make_config(**{name: bad})
        assert "\n" not in str(e.value)
    for bad in BAD:  # NaN and inf name the value itself
        with pytest.raises(ValueError) as e:
            make_config(**{name: bad})
        _one_line(e, name)


def test_reward_weights_refuse_nan_and_inf():
    for bad in BAD:
        with pytest.raises(ValueError) as e:
            make_config(reward_weights={"goal": bad})
        _one_line(e, "reward_weights.goal")


def test_a_nan_in_a_levels_env_is_refused_before_the_run():
    suite = {"name": "s", "controllers": ["apf"],
             "levels": [{"label": "x", "attack": "none", "env": {"moving_speed": math.nan}}]}
    with pytest.raises(BenchError) as e:
        parse_suite(suite)
    _one_line(e, "moving_speed")


@pytest.mark.parametrize("name", sorted(available_attacks()))
def test_every_numeric_attack_parameter_refuses_nan_and_inf(name):
    for key in _numeric(attack_parameters(resolve_attack(name))):
        for bad in BAD:
            with pytest.raises(ValueError) as e:
                make_attack(name, **{key: bad})
            _one_line(e, key)


@pytest.mark.parametrize("name", sorted(available_defenses()))
def test_every_numeric_defense_parameter_refuses_nan_and_inf(name):
    for key in _numeric(defense_parameters(resolve_defense(name))):
        for bad in BAD:
            with pytest.raises((ValueError, BenchError)) as e:
                make_defense(name, **{key: bad})
            _one_line(e, key)


def _train_fields(cls, prefix=""):
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else (
            f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
        if dataclasses.is_dataclass(default):
            yield from _train_fields(type(default), f"{prefix}{f.name}.")
        elif isinstance(default, int | float) and not isinstance(default, bool):
            yield f"{prefix}{f.name}"


@pytest.mark.parametrize("key", sorted(_train_fields(TrainConfig)))
def test_every_numeric_training_setting_refuses_nan_and_inf(key):
    for bad in ("nan", "inf", "-inf"):
        with pytest.raises(BenchError) as e:
            load_config("ddpg", [f"{key}={bad}"])
        _one_line(e, key.split(".")[-1])


def test_an_unknown_parameter_is_one_error_type_in_every_registry():
    for make, spec in ((make_controller, "apf"), (make_attack, "onpath"),
                       (make_defense, "scan")):
        with pytest.raises(UnknownParameterError, match=r"unknown parameter\(s\) \['nope'\]"):
            make(spec, nope=1)


def test_numpy_scalars_count_as_numbers_and_bools_do_not():
    import numpy as np

    from bench.validation import is_int, is_number

    assert is_number(np.float32(1.5)) and is_number(np.int64(3)) and is_number(2.0)
    assert is_int(np.int64(3)) and not is_int(np.float64(3.0))
    assert not any(f(b) for f in (is_int, is_number) for b in (True, np.bool_(True)))
    assert not is_number(np.float64("nan")) and not is_number(float("inf"))


@pytest.mark.parametrize(("key", "value"), [
    ("moving_speed", 1e6), ("n_obstacles", 1_000_000), ("world_size", 1e6),
    ("scan_rays", 100_000), ("obstacle_max", 80.0)])
def test_env_values_beyond_what_the_world_can_hold_are_refused(key, value):
    """Upper bounds: movers that jump out of the world and back, grids or scans that
    would take gigabytes."""
    with pytest.raises(ValueError, match=key):
        make_config(**{key: value})
