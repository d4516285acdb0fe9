"""A training study as defined (``agents/studies.yaml``) and as trained
(``<runs>/<study>/study.json``): :class:`Study`, with one reader for both.

``bench train --study`` writes it; ``bench paper --study`` reads it without importing the
agents package. ``schema_version`` 2 is the first written; a ``study.json`` without one
is version 1, the same fields (:meth:`Study.from_json` is the one place that knows).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from bench.errors import BenchError
from bench.validation import record_version

SCHEMA_VERSION = 2
VARIANT_KEYS = ("agent", "set", "shipped", "from", "vs")
STUDY_KEYS = ("study", "description", "levels", "baseline", "variants", "seeds", "steps",
              "schema_version")


@dataclass(frozen=True)
class Variant:
    """One recipe of a study: an agent with ``--set`` overrides, or seeds trained elsewhere."""

    agent: str
    set: tuple[str, ...] = ()  # agent config overrides, applied in order
    shipped: bool = False  # the agent's shipped checkpoints: not trained by the study
    source: str | None = None  # ``from: STUDY/VARIANT``: that variant's seeds, same recipe
    vs: str | None = None  # the variant it is compared with (None: the study's baseline)

    def trained_elsewhere(self) -> str | None:
        """``shipped`` or ``from STUDY/VARIANT`` when its study does not train it."""
        if self.shipped:
            return "shipped"
        return f"from {self.source}" if self.source else None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"agent": self.agent}
        if self.set:
            out["set"] = list(self.set)
        if self.shipped:
            out["shipped"] = True
        if self.source is not None:
            out["from"] = self.source
        if self.vs is not None:
            out["vs"] = self.vs
        return out

    @classmethod
    def from_json(cls, data: Any, where: str) -> Variant:
        if not isinstance(data, dict):
            raise BenchError(f"{where}: must be a mapping with keys {', '.join(VARIANT_KEYS)}")
        unknown = sorted(set(data) - set(VARIANT_KEYS))
        if unknown:
            raise BenchError(f"{where}: unknown key(s) {unknown}; valid: "
                             f"{', '.join(VARIANT_KEYS)}")
        sets = data.get("set") or []
        if not (isinstance(sets, list) and all(isinstance(s, str) for s in sets)):
            raise BenchError(f"{where}: set must be a list of key=value strings")
        return cls(agent=str(data.get("agent")), set=tuple(sets),
                   shipped=bool(data.get("shipped", False)),
                   source=None if data.get("from") is None else str(data["from"]),
                   vs=None if data.get("vs") is None else str(data["vs"]))


@dataclass
class Study:
    study: str  # its name
    description: str
    levels: tuple[str, ...]  # suite level labels it is judged on
    baseline: str  # the variant the others are compared with
    variants: dict[str, Variant]
    seeds: tuple[int, ...] = ()  # trained so far (study.json only)
    steps: int | None = None  # env steps per run asked for (None: each config's)
    schema_version: int = field(default=SCHEMA_VERSION)

    def vs(self, variant: str) -> str:
        """The variant ``variant`` is compared with."""
        return self.variants[variant].vs or self.baseline

    def to_json(self) -> dict[str, Any]:
        return {"study": self.study, "description": self.description,
                "levels": list(self.levels), "baseline": self.baseline,
                "variants": {k: v.to_json() for k, v in self.variants.items()},
                "seeds": list(self.seeds), "steps": self.steps,
                "schema_version": self.schema_version}

    @classmethod
    def from_json(cls, data: Any, source: str = "study") -> Study:
        """A study definition or record; a malformed one is a one-line error."""
        if not isinstance(data, dict):
            raise BenchError(f"{source}: must be a mapping with keys {', '.join(STUDY_KEYS)}")
        record_version(data, SCHEMA_VERSION, source)
        unknown = sorted(set(data) - set(STUDY_KEYS))
        if unknown:
            raise BenchError(f"{source}: unknown key(s) {unknown}; valid: {', '.join(STUDY_KEYS)}")
        variants = data.get("variants")
        if not isinstance(variants, dict) or not variants:
            raise BenchError(f"{source}: variants must be a non-empty mapping")
        levels = data.get("levels") or []
        if not (isinstance(levels, list) and all(isinstance(lv, str) for lv in levels)):
            raise BenchError(f"{source}: levels must be a list of level labels")
        try:
            seeds = tuple(int(s) for s in data.get("seeds") or [])
            steps = None if data.get("steps") is None else int(data["steps"])
        except (TypeError, ValueError) as e:
            raise BenchError(f"{source}: seeds and steps must be integers ({e})") from e
        return cls(study=str(data.get("study", "")), description=str(data.get("description", "")),
                   levels=tuple(levels), baseline=str(data.get("baseline")),
                   variants={str(k): Variant.from_json(v, f"{source} variant {k}")
                             for k, v in variants.items()},
                   seeds=seeds, steps=steps, schema_version=SCHEMA_VERSION)
