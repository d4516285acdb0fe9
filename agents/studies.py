"""Training studies: ``bench train --study NAME`` trains every variant of a study.

A study (``agents/studies.yaml``) names variants, each an agent recipe plus ``--set``
overrides, the suite levels it is judged on and the variant the others are compared
with. Every variant's seeds go to ``<root>/<study>/<variant>/seed<S>`` as ordinary
training runs (card, logs, best checkpoint; resumable), all of them in one pool, and
``<root>/<study>/study.json`` records what was asked for, so ``bench paper --study``
(:mod:`bench.analysis.studies`) reports it without importing this package. A variant
marked ``shipped: true`` is the agent's shipped checkpoints, and one with
``from: STUDY/VARIANT`` is that variant's seeds (the same recipe, checked here): neither
is trained again.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from agents.config import AGENTS, load_config
from agents.multiseed import TrainJob
from bench.errors import BenchError
from bench.harness.study_record import Study, Variant

STUDY_FILE = "study.json"
DEFAULT_ROOT = Path("runs") / "studies"


def studies() -> dict[str, Any]:
    return yaml.safe_load((resources.files("agents") / "studies.yaml").read_text()) or {}


def load_study(name: str) -> Study:
    """The study's checked definition: every variant's recipe loads."""
    known = studies()
    if name not in known:
        raise BenchError(f"unknown study {name!r}; valid: {', '.join(sorted(known))}")
    study = Study.from_json({"study": name, **known[name]}, f"study {name}")
    if study.baseline not in study.variants:
        raise BenchError(f"study {name}: baseline {study.baseline!r} is not a variant")
    for v, spec in study.variants.items():
        if spec.agent not in AGENTS:
            raise BenchError(f"study {name} variant {v}: agent {spec.agent!r}; valid: "
                             f"{', '.join(AGENTS)}")
        if spec.shipped and spec.set:
            raise BenchError(f"study {name} variant {v}: a shipped variant takes no 'set'")
        if spec.source is not None:
            _check_from(known, name, v, spec)
        if study.vs(v) not in study.variants:
            raise BenchError(f"study {name} variant {v}: vs {spec.vs!r} is not a variant")
        load_config(spec.agent, list(spec.set))  # a bad override fails here
    return study


def _check_from(known: dict[str, Any], name: str, v: str, spec: Variant) -> None:
    """``from: STUDY/VARIANT`` must name a trained variant of the very same recipe."""
    study, _, other = str(spec.source).partition("/")
    raw = (known.get(study) or {}).get("variants", {}).get(other)
    where = f"study {name} variant {v}: from {spec.source!r}"
    if raw is None:
        raise BenchError(f"{where} names no variant (write STUDY/VARIANT of agents/studies.yaml)")
    src = Variant.from_json(raw, f"study {study} variant {other}")
    if spec.shipped or src.shipped or src.source:
        raise BenchError(f"{where}: reuse a trained variant, not a shipped or reused one")
    if (src.agent, src.set) != (spec.agent, spec.set):
        raise BenchError(f"{where} is another recipe (agent and set must be the same)")


def study_jobs(name: str, seeds: list[int], root: Path, steps: int | None = None,
               threads: int = 1, variants: list[str] | None = None,
               extra: list[str] | None = None) -> list[TrainJob]:
    """One training job per (variant, seed), for :func:`agents.multiseed.train_jobs`;
    ``variants`` picks some (default all), ``extra`` overrides go after each variant's."""
    study = load_study(name)
    unknown = sorted(set(variants or []) - set(study.variants))
    if unknown:
        raise BenchError(f"study {name}: unknown variant(s) {unknown}; valid: "
                         f"{', '.join(study.variants)}")
    jobs = []
    for v, spec in study.variants.items():
        if (variants is not None and v not in variants) or spec.trained_elsewhere():
            continue  # shipped (agents/checkpoints/<agent>) or another study's: trained already
        for s in seeds:
            jobs.append(TrainJob(f"{v} seed {s}", spec.agent, s, root / name / v / f"seed{s}",
                                 steps, (*spec.set, *(extra or [])), threads))
    return jobs


def write_manifest(name: str, seeds: list[int], root: Path, steps: int | None) -> Path:
    """``<root>/<study>/study.json``: the study as trained (seeds merged with earlier runs)."""
    study = load_study(name)
    path = root / name / STUDY_FILE
    old = Study.from_json(json.loads(path.read_text()), str(path)).seeds \
        if path.exists() else ()
    study.seeds, study.steps = tuple(sorted(set(old) | set(seeds))), steps
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(study.to_json(), indent=2) + "\n")
    return path
