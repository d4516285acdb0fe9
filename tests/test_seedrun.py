"""One state per training seed: the loader, the trainer and the studies agree on it."""

from __future__ import annotations

import json

import pytest

from agents.checkpoint import ACTOR_FILE, CARD_FILE
from agents.controller import DDPGController
from agents.seedrun import SeedRun, SeedState, seed_runs, trained

DONE = {"complete": True, "interrupted": False}

CASES = {  # folder -> (card text or None, weights?, state)
    "seed0": (json.dumps(DONE), True, SeedState.DONE),
    "seed1": (json.dumps({"steps": 100}), True, SeedState.PARTIAL),  # no `complete`
    "seed2": ("{not json", True, SeedState.PARTIAL),  # a corrupt card
    "seed3": (json.dumps(DONE), False, SeedState.PARTIAL),  # a card without weights
    "seed4": (None, True, SeedState.PARTIAL),  # weights without a card
    "seed5": (json.dumps({"complete": True, "interrupted": True}), True, SeedState.PARTIAL),
    "seed6": (json.dumps({"complete": False}), True, SeedState.PARTIAL),  # still training
    "seed7": (None, False, SeedState.TODO),
    "seed10": (json.dumps(DONE), True, SeedState.DONE),
}


@pytest.fixture
def root(tmp_path):
    for name, (card, weights, _) in CASES.items():
        f = tmp_path / name
        f.mkdir()
        if card is not None:
            (f / CARD_FILE).write_text(card)
        if weights:
            (f / ACTOR_FILE).write_bytes(b"")  # the state reads only that it is there
    return tmp_path


def test_each_card_case_has_one_state(root):
    for name, (*_, want) in CASES.items():
        assert SeedRun(root / name).state() is want, name


def test_the_loader_loads_exactly_the_done_seeds_in_seed_order(root):
    assert [r.name for r in seed_runs(root)] == [f"seed{k}" for k in (0, 1, 2, 3, 4, 5, 6, 7,
                                                                    10)]
    assert [r.name for r in trained(root)] == ["seed0", "seed10"]
    # Episode s runs names[s % len(names)]: the studies and the report credit it by this list.
    assert DDPGController.training_seed_names(checkpoint_dir=str(root)) == ["seed0", "seed10"]


def test_the_trainer_skips_exactly_the_done_seeds(root, capsys):
    from agents.multiseed import TrainJob, train_jobs

    jobs = [TrainJob(n, "ddpg", 0, root / n, steps=1) for n in ("seed0", "seed10")]
    assert train_jobs(jobs) == []  # both done: nothing is trained
    assert capsys.readouterr().out.count("already trained") == 2
