"""Training is deterministic and ships loadable, unpickle-free checkpoints."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest
from conftest import TINY, bench_here
from safetensors.torch import load_file

from agents.checkpoint import ACTOR_FILE, CARD_FILE, load_checkpoint
from agents.config import load_config
from agents.controller import DDPGController, EDDPGController
from agents.train import learning_rate, make_noise, train
from bench.errors import BenchError


@pytest.fixture(scope="module")
def tiny_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("train")
    cards = {}
    for name, agent in (("a", "eddpg"), ("b", "eddpg"), ("c", "ddpg")):
        cards[name] = train(agent, 3, root / name, steps=800, overrides=TINY, progress=False)
    return root, cards


def test_tiny_training_is_deterministic(tiny_runs):
    root, _ = tiny_runs
    a, b = load_file(str(root / "a" / ACTOR_FILE)), load_file(str(root / "b" / ACTOR_FILE))
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k].numpy(), b[k].numpy()), k
    la = (root / "a" / "train_log.csv").read_text().splitlines()
    lb = (root / "b" / "train_log.csv").read_text().splitlines()
    assert [r.split(",")[3:] for r in la] == [r.split(",")[3:] for r in lb]  # times differ


def test_checkpoint_card_and_logs(tiny_runs):
    root, _ = tiny_runs
    card = json.loads((root / "a" / CARD_FILE).read_text())
    arch = card["architecture"]
    assert arch["obs_dim"] == 17 * arch["frame_stack"] and arch["frame_stack"] == 2
    assert card["seed"] == 3 and card["complete"] is True
    assert isinstance(card["git_dirty_code"], list) and "git_commit" in card
    assert card["hyperparameters"]["per"] is True
    assert {"torch", "stable-baselines3", "gymnasium"} <= set(card["versions"])
    assert "clean" in card["validation"] and "attack" in card["validation"]
    header = (root / "a" / "train_episodes.csv").read_text().splitlines()[0]
    assert header == "episode,step,return,length,outcome,attacked"


def test_save_load_same_actions(tiny_runs):
    root, _ = tiny_runs
    import gymnasium as gym

    import bench

    ctrl = EDDPGController(checkpoint_dir=str(root / "a"))
    direct = load_checkpoint(root / "a")
    env = gym.make(bench.ENV_ID)
    env.reset(seed=5)
    p = env.unwrapped.perceive()
    ctrl.reset(p, seed=5)
    # At reset the stack is the first vector repeated (gymnasium's FrameStack "reset" pad).
    a1, a2 = ctrl.act(p), direct(np.concatenate([p.vector, p.vector]))
    np.testing.assert_array_equal(a1, a2)
    assert a1.shape == (2,) and np.all(np.abs(a1) <= 1)
    env.step(a1.astype(np.float32))
    p1 = env.unwrapped.perceive()
    np.testing.assert_array_equal(ctrl.act(p1), direct(np.concatenate([p.vector, p1.vector])))


def test_missing_checkpoint_names_train_command(tmp_path):
    with pytest.raises(BenchError, match="bench train --agent ddpg"):
        DDPGController(checkpoint_dir=str(tmp_path))


def test_truncated_checkpoint_is_refused(tiny_runs, tmp_path):
    root, _ = tiny_runs
    (tmp_path / CARD_FILE).write_text((root / "c" / CARD_FILE).read_text())
    data = (root / "c" / ACTOR_FILE).read_bytes()
    (tmp_path / ACTOR_FILE).write_bytes(data[: len(data) // 2])
    with pytest.raises(BenchError, match="truncated or corrupt"):
        load_checkpoint(tmp_path)


def test_wrong_architecture_is_refused(tiny_runs, tmp_path):
    root, _ = tiny_runs
    card = json.loads((root / "c" / CARD_FILE).read_text())
    card["architecture"]["net_arch"] = [32, 32]
    (tmp_path / CARD_FILE).write_text(json.dumps(card))
    (tmp_path / ACTOR_FILE).write_bytes((root / "c" / ACTOR_FILE).read_bytes())
    with pytest.raises(BenchError, match="does not match"):
        load_checkpoint(tmp_path)
    with pytest.raises(BenchError, match="observations of size"):
        load_checkpoint(root / "c", obs_dim=21)


class _Boom:
    def __reduce__(self):
        return (exec, ("open(__import__('os').environ['BOOM_FILE'], 'w').write('x')",))


def test_malicious_pickle_is_not_executed(tiny_runs, tmp_path, monkeypatch):
    root, _ = tiny_runs
    flag = tmp_path / "pwned"
    monkeypatch.setenv("BOOM_FILE", str(flag))
    (tmp_path / CARD_FILE).write_text((root / "c" / CARD_FILE).read_text())
    (tmp_path / ACTOR_FILE).write_bytes(pickle.dumps(_Boom()))
    with pytest.raises(BenchError):
        load_checkpoint(tmp_path)
    assert not flag.exists()


def test_hparam_overrides_are_validated():
    assert load_config("eddpg", ["adversarial.p_attack=0.7"]).adversarial.p_attack == 0.7
    with pytest.raises(BenchError, match="unknown key"):
        load_config("ddpg", ["learnin_rate=1"])
    with pytest.raises(BenchError, match="unknown agent"):
        load_config("ppo")


@pytest.mark.parametrize(("agent", "item", "pattern"), [
    ("eddpg", "noise.sgma=0.1", r"training config noise: unknown key 'sgma'; valid: type, sigma"),
    ("eddpg", "adversarial.size=[2.5]", r"adversarial.size=\[2.5\] is invalid: must be a list "
     "of 2 values"),
    ("ddpg", "net_arch=[64, wide]", r"net_arch\[1\]='wide' is invalid: must be an integer"),
    ("ddpg", "gamma=1.5", r"gamma=1.5 is invalid: must be in \(0, 1\]"),
    ("ddpg", "per=true", r"per=True is invalid: prioritized replay is eddpg's"),
    ("eddpg", "adversarial.p_attack=2", r"p_attack=2.0 must be in \[0, 1\]"),
    ("ddpg", "n_step=0", r"n_step=0 is invalid: must be an integer >= 1"),
    ("ddpg", "learning_rate=1e-4", None),  # YAML 1.1 reads 1e-4 as text: still a number
])
def test_typed_training_config_names_the_bad_key(agent, item, pattern):
    if pattern is None:
        assert load_config(agent, [item]).learning_rate == 1e-4
        return
    with pytest.raises(BenchError, match=pattern):
        load_config(agent, [item])


def test_learning_rate_decays_linearly_when_asked():
    assert learning_rate(load_config("ddpg", ["learning_rate_final=null"])) == 1e-3
    sched = learning_rate(load_config("ddpg", ["learning_rate_final=1e-4"]))
    # SB3 passes progress_remaining: 1 at the first step, 0 at the last
    assert sched(1.0) == pytest.approx(1e-3)
    assert sched(0.5) == pytest.approx(5.5e-4)
    assert sched(0.0) == pytest.approx(1e-4)
    with pytest.raises(BenchError, match="learning_rate_final"):
        learning_rate(load_config("ddpg", ["learning_rate_final=0.01"]))


@pytest.mark.parametrize(("agent", "base"), [("ddpg-strong", "ddpg"),
                                             ("eddpg-strong", "eddpg")])
def test_a_strong_recipe_is_its_base_with_3_step_returns(agent, base):
    assert load_config(agent) == load_config(base, ["n_step=3"])
    assert load_config(agent, ["gamma=0.9"]) == load_config(base, ["n_step=3", "gamma=0.9"])


def test_a_recipe_names_only_another_recipe_as_its_base(tmp_path, monkeypatch):
    import types

    import agents.config as config

    for name, text in (("a", "base: b\nn_step: 2\n"), ("b", "base: a\n"),
                       ("c", "base: nope\n"), ("d", "gamma: 0.9\nnoise: {sigma: 0.2}\n"),
                       ("e", "base: d\nnoise: {type: ou}\n")):
        (tmp_path / f"{name}.yaml").write_text(text)
    monkeypatch.setattr(config, "resources", types.SimpleNamespace(files=lambda _: tmp_path))
    monkeypatch.setattr(config, "AGENTS", ("a", "b", "c", "d", "e"))
    assert config.recipe("e") == {"gamma": 0.9, "noise": {"sigma": 0.2, "type": "ou"}}
    with pytest.raises(BenchError, match=r"agents/c.yaml: base 'nope' is not another recipe; "
                                         r"valid: a, b, d, e"):
        config.recipe("c")
    with pytest.raises(BenchError, match=r"agents/b.yaml: base 'a' is not another recipe"):
        config.recipe("a")  # a -> b -> a


@pytest.mark.parametrize("agent", ["ddpg-strong", "eddpg-strong"])
def test_the_shipped_strong_seeds_were_trained_by_the_strong_recipe(agent):
    """Five seeds each, every card's hyperparameters the recipe's. ddpg-strong's seeds come
    from study competence's n-step variant: save_every, the resume period, postdates them
    and does not change the weights (tests/test_resume.py)."""
    from agents.checkpoint import shipped_dir
    from agents.seedrun import trained

    want = json.loads(json.dumps(load_config(agent).to_dict()))  # as a card holds it
    runs = trained(shipped_dir(agent))
    assert [r.index for r in runs] == [0, 1, 2, 3, 4]
    for run in runs:
        card = run.card() or {}
        got = {**card["hyperparameters"], "save_every": want["save_every"]}
        assert got == want and card["seed"] == run.index and card["complete"], run.name


@pytest.mark.parametrize("name", ["ddpg", "eddpg", "eddpg-motion", "ddpg-strong",
                                  "eddpg-strong"])
def test_shipped_agents_act_finite_and_bounded(name):
    import gymnasium as gym

    import bench
    from bench.harness.controllers import make_controller
    from bench.harness.rollout import rollout

    ctrl = make_controller(name)  # the shipped checkpoints, all seeds
    env = gym.make(bench.ENV_ID, attack="random", attack_params={"n_phantoms": 3})
    for seed in range(3):  # one episode per shipped training seed
        tr = rollout(env, ctrl, seed=seed)
        assert np.all(np.isfinite(tr.actions)) and np.all(np.abs(tr.actions) <= 1.0)
    rng = np.random.default_rng(0)
    p = env.unwrapped.perceive()
    from dataclasses import replace

    for _ in range(200):  # arbitrary vectors in the observation box
        v = rng.uniform(-1, 1, 17).astype(np.float32)
        a = ctrl.act(replace(p, vector=v, t=p.t + 1))
        assert a.shape == (2,) and np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0)


@pytest.mark.parametrize("p_attack", [0.0, 1.0])
def test_adversarial_flag_reaches_the_final_step(p_attack):
    """The episode log reads ``attacked`` from the last step's info, not from reset."""
    import gymnasium as gym

    import bench
    from agents.wrappers import AdversarialConfig, AdversarialMixture

    env = AdversarialMixture(gym.make(bench.ENV_ID), AdversarialConfig(p_attack=p_attack), seed=0)
    _, info = env.reset(seed=5)
    assert info["attacked"] is bool(p_attack)
    for _ in range(3):
        *_, info = env.step(np.zeros(2, dtype=np.float32))
        assert info["attacked"] is bool(p_attack)
        assert (len(info["phantoms"]) > 0) is bool(p_attack)


def test_attack_curriculum_ramps_p_attack():
    import gymnasium as gym

    import bench
    from agents.wrappers import AdversarialConfig, AdversarialMixture

    cfg = AdversarialConfig(p_attack=0.8, ramp_steps=40)
    env = AdversarialMixture(gym.make(bench.ENV_ID), cfg, seed=0, step_scale=4)
    assert env.p_attack == 0.0  # nothing attacked before training starts
    _, info = env.reset(seed=1)
    assert info["attacked"] is False
    for _ in range(5):  # 5 local steps x 4 envs = half the ramp
        env.step(np.zeros(2, dtype=np.float32))
    assert env.p_attack == pytest.approx(0.4)
    for _ in range(20):
        env.step(np.zeros(2, dtype=np.float32))
    assert env.p_attack == pytest.approx(0.8)  # capped at p_attack
    with pytest.raises(ValueError, match="ramp_steps"):
        AdversarialConfig(ramp_steps=-1)


def test_eddpg_ou_noise_has_the_gaussian_baselines_spread():
    """FIDELITY: eddpg's OU sigma is set so its stationary std equals ddpg's sigma."""
    ou = make_noise(load_config("eddpg").noise, n_envs=1, seed=0)
    draws = np.array([ou() for _ in range(60_000)])[1_000:]
    assert draws.std() == pytest.approx(load_config("ddpg").noise.sigma, rel=0.05)
    lag1 = np.corrcoef(draws[:-1, 0], draws[1:, 0])[0, 1]
    assert lag1 > 0.9  # and, unlike the Gaussian, correlated in time


@pytest.mark.filterwarnings("ignore:`torch.jit.script_method` is deprecated:DeprecationWarning")
def test_training_levers_change_what_they_name():  # (torch.compile's import warns, in torch)
    """bench perf --train: the shipped recipe makes 2 updates per 4 transitions, with 8
    envs 2 per 8, gradient_steps=1 halves it; rollout_only makes none; torch_compile
    changes only how the same networks run."""
    from agents.perf import LEVERS, lever_speed

    want = {"sb3_update": 0.5, "shipped": 0.5, "8_envs": 0.25, "gradient_steps_1": 0.25,
            "rollout_only": 0.0, "torch_compile": 0.5}
    for name, ratio in want.items():
        got = lever_speed(LEVERS[name], 400, extra=("buffer_size=5000",))
        assert got["updates_per_transition"] == pytest.approx(ratio, abs=0.02), name
        assert got["env_steps_per_s"] > 0


def test_bench_perf_times_the_picked_levers_beside_the_baseline():
    r = bench_here("perf", "--json", "--train", "--levers", "shipped", "--train-steps", "300",
                   "--controllers", "", "--no-defenses", "--seconds", "0.1")
    train = json.loads(r.stdout)["train"]
    assert list(train["levers"]) == ["sb3_update", "shipped"] and "sb3_defaults" not in train
    assert train["levers"]["sb3_update"]["speedup"] == 1.0
    assert train["levers"]["shipped"]["updates_per_transition"] == pytest.approx(0.5, abs=0.02)


def test_picked_levers_keep_their_order_and_the_baseline():
    from agents.perf import LEVERS, pick_levers

    assert pick_levers(["wide_256", "shipped"]) == ["sb3_update", "shipped", "wide_256"]
    assert pick_levers(None) == [*LEVERS, "sb3_defaults"]
    with pytest.raises(BenchError, match=r"unknown lever\(s\) fast"):
        pick_levers(["fast"])


def test_an_agent_trained_on_more_obstacles_drives_the_paper_env_as_its_own(tmp_path):
    """Trained to observe the 8 nearest obstacles (env n_closest 8), the controller builds
    that vector from the perceived boxes in an env that shows 5: the episode is the one it
    drives in an 8-obstacle env, step for step."""
    import gymnasium as gym

    import bench
    from bench.env.perception import obs_size, vector_with
    from bench.harness.rollout import rollout

    train("ddpg", 0, tmp_path / "wide", steps=400, overrides=[*TINY, "env.n_closest=8"],
          progress=False)
    ctrl = DDPGController(checkpoint_dir=str(tmp_path / "wide"))
    assert (ctrl.n_closest, ctrl.obs_dim) == (8, obs_size(8))
    own = rollout(gym.make(bench.ENV_ID, n_closest=8, max_steps=60), ctrl, seed=3)
    paper = rollout(gym.make(bench.ENV_ID, max_steps=60), ctrl, seed=3)
    assert own.steps > 10 and np.array_equal(own.poses, paper.poses)
    env = gym.make(bench.ENV_ID, n_closest=8).unwrapped  # the rebuilt vector is the env's
    env.reset(seed=4)
    for _ in range(15):
        p = env.perceive()
        assert np.array_equal(vector_with(p, 8, "ego"), p.vector)
        env.step(np.array([0.6, 0.2]))


@pytest.mark.parametrize("agent", ["ddpg", "eddpg", "eddpg-motion"])
def test_the_training_vec_env_gives_what_sb3s_deep_copies_give(agent):
    """Infos handed on without SB3's deep copy hold, after later steps and resets, what
    the copied ones hold: terminal observations included (short episodes, so some end)."""
    from agents.train import make_vec_env

    hp = load_config(agent, ["env.max_steps=7"])
    fresh, copied = make_vec_env(hp, seed=3), make_vec_env(hp, seed=3)
    copied.buf_infos = list(copied.buf_infos)  # SB3's own deep copy
    assert type(fresh.buf_infos) is not list
    steps = [(fresh.reset(), copied.reset())]
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.uniform(-1, 1, (hp.n_envs, 2)).astype(np.float32)
        steps.append((fresh.step(a), copied.step(a)))
    ends = 0
    for f, c in steps[1:]:
        for fi, ci in zip(f[3], c[3], strict=True):
            assert fi.keys() == ci.keys()
            ends += "terminal_observation" in fi
            for k in fi:
                x, y = fi[k], ci[k]
                if k == "episode":  # Monitor's summary; its "t" is wall-clock time
                    x, y = ({n: v for n, v in e.items() if n != "t"} for e in (x, y))
                np.testing.assert_array_equal(np.asarray(x, dtype=object),
                                              np.asarray(y, dtype=object), err_msg=k)
        for x, y in zip(f[:3], c[:3], strict=True):
            np.testing.assert_array_equal(x, y)
    assert ends >= hp.n_envs


def test_bench_perf_repeats_take_each_levers_median_over_rounds():
    r = bench_here("perf", "--json", "--train", "--levers", "shipped", "--train-steps", "300",
                   "--train-repeats", "3", "--controllers", "", "--no-defenses",
                   "--seconds", "0.1")
    train = json.loads(r.stdout)["train"]
    assert train["repeats"] == 3
    for lever in train["levers"].values():
        runs = lever["env_steps_per_s_runs"]
        assert len(runs) == 3 and lever["env_steps_per_s"] == sorted(runs)[1]
    base = train["levers"]["sb3_update"]["env_steps_per_s_runs"]
    assert train["levers"]["shipped"]["speedup_runs"] == [
        round(s / b, 2) for s, b in zip(train["levers"]["shipped"]["env_steps_per_s_runs"],
                                        base, strict=True)]
    bad = bench_here("perf", "--train", "--train-repeats", "0", check=False)
    assert bad.returncode != 0 and "--train-repeats" in bad.stderr
