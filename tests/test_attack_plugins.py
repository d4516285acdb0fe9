"""Attacks are plugins: found by entry point (the example package) and by module:Class,
their parameters checked with the bad one named, their faults contained to error rows."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
from conftest import SMALL_ENV, cli, one_line_error, suite_file

import bench
from bench.env.attacks import available_attacks, make_attack, resolve_attack
from bench.errors import BenchError, UnknownNameError


def test_the_example_package_is_found_by_its_entry_point():
    assert available_attacks()["ambush"] == "bench_ambush:AmbushAttack"
    atk = make_attack("ambush", n_phantoms=2, trigger=8.0)
    assert type(atk).__name__ == "AmbushAttack" and atk.params()["trigger"] == 8.0
    env = gym.make(bench.ENV_ID, attack="ambush", attack_params={"trigger": 8.0},
                   n_obstacles=6, start_target_min=15.0, start_target_max=20.0)
    env.reset(seed=3)
    base = env.unwrapped
    seen = []
    for _ in range(200):
        _, _, term, trunc, info = env.step(np.array([0.6, 0.0], dtype=np.float32))
        far = info["distance_to_target"] > 8.0
        seen.append((far, info["phantoms"].copy()))
        if term or trunc:
            break
    assert all(len(p) == 0 for far, p in seen if far)  # nothing before the trigger
    sprung = [p for far, p in seen if not far and len(p)]
    assert base.attack is not None
    if sprung:  # once sprung, fixed in the world
        assert all(np.array_equal(p, sprung[0]) for p in sprung)


def test_module_class_specs_and_bad_specs():
    assert resolve_attack("faulty_attacks:AheadOfStart").__name__ == "AheadOfStart"
    env = gym.make(bench.ENV_ID, attack="faulty_attacks:AheadOfStart")
    _, info = env.reset(seed=0)
    assert len(info["phantoms"]) == 1
    with pytest.raises(UnknownNameError, match=r"unknown attack 'lidar'; valid: .*ambush.*"
                                                r"none.*onpath"):
        make_attack("lidar")
    with pytest.raises(BenchError, match="is not an attack class"):
        make_attack("faulty_attacks:NotAnAttack")
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['trigr'\]; valid: "
                                         r"n_phantoms, size, p_active, trigger"):
        make_attack("ambush", trigr=3)
    with pytest.raises(ValueError, match=r"trigger=-1 is invalid: must be a number > 0"):
        make_attack("ambush", trigger=-1)


def test_faulty_attacks_are_error_rows_and_the_run_goes_on(tmp_path):
    p = suite_file(tmp_path, f"""\
name: attacks
episodes: 2
block: 2
env: {SMALL_ENV}
controllers: ['plugins:Homing']
levels:
  - {{label: clean}}
  - {{label: ambush, attack: ambush, params: {{trigger: 30.0}}}}
  - {{label: ahead, attack: 'faulty_attacks:AheadOfStart'}}
  - {{label: nan, attack: 'faulty_attacks:NaNPhantom'}}
  - {{label: flat, attack: 'faulty_attacks:FlatPhantom'}}
  - {{label: raises, attack: 'faulty_attacks:RaisingAttack'}}
  - {{label: inverted, attack: 'faulty_attacks:InvertedPhantom'}}
  - {{label: far, attack: 'faulty_attacks:FarPhantom'}}
""")
    out = tmp_path / "out"
    r = cli("run", "--suite", str(p), "--out", str(out), "--workers", "2", "--no-progress",
            "--no-report")
    assert r.returncode == 0, r.stderr
    df = pd.read_csv(out / "episodes.csv", keep_default_na=False, na_values=[""])
    by = df.groupby("level")["outcome"]
    assert (by.apply(lambda s: (s == "error").all())[["nan", "flat", "raises"]]).all()
    assert not (df[df.level.isin(["clean", "ambush", "ahead"])]["outcome"] == "error").any()
    err = df.set_index("level")["error"]
    assert "non-finite" in err["nan"].iloc[0] and "shape (4,)" in err["flat"].iloc[0]
    assert err["raises"].iloc[0] == "RuntimeError: attack exploded on purpose"
    for level in ("inverted", "far"):
        assert (df[df.level == level].outcome == "error").all()
        assert "xmin < xmax and ymin < ymax, within 10 world sides" in err[level].iloc[0]


@pytest.mark.parametrize(("level", "pattern"), [
    ("{label: x, attack: ambush, params: {trigr: 3}}",
     r"level 'x': attack 'ambush': unknown parameter\(s\) \['trigr'\]; valid: n_phantoms"),
    ("{label: x, attack: ambush, params: {trigger: -1}}", r"trigger=-1 is invalid"),
    ("{label: x, attack: 'faulty_attacks:NotAnAttack'}", r"is not an attack class"),
    ("{label: x, attack: 'no_such_mod:Attack'}", r"cannot import module 'no_such_mod'"),
])
def test_bad_attack_in_a_suite_is_one_line(tmp_path, level, pattern):
    p = suite_file(tmp_path, f"name: bad\nenv: {SMALL_ENV}\ncontrollers: ['plugins:Homing']\n"
                   f"levels: [{level}]\n")
    one_line_error(cli("run", "--suite", str(p), "--out", str(tmp_path / "o")), pattern)


def test_an_attack_without_phantoms_or_tamper_cannot_be_built():
    from bench.api import Attack

    class Nothing(Attack):
        name = "nothing"

    with pytest.raises(TypeError, match="abstract method tamper"):
        Nothing()
