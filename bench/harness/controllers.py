"""The Controller protocol and the plugin registry.

A controller sees a :class:`bench.env.perception.Perception` (pose, speed, target, perceived
obstacles with phantoms unmarked, the RL vector) and returns [throttle, steering] in
[-1, 1]. Controllers are found by built-in name, by entry point (group
``bench.controllers``) or by a ``module:Class`` spec; each takes keyword parameters.

A controller class that sets ``ground_truth = True`` (the ``oracle`` baseline) is handed
the privileged perception (real obstacles only) by :func:`bench.harness.rollout.rollout`.
"""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from bench.env.perception import Perception
from bench.errors import BenchError, check_parameters
from bench.plugins import load_named, with_entry_points

ENTRY_POINT_GROUP = "bench.controllers"

BUILTINS: dict[str, str] = {
    "apf": "planners.apf:APFController",
    "apf-escape": "planners.apf:APFEscapeController",
    "rrtstar": "planners.rrtstar:RRTStarController",
    "rrtstar-predict": "planners.rrtstar:PredictiveRRTStarController",
    "oracle": "planners.rrtstar:OracleController",
    "blind": "planners.pure_pursuit:BlindController",
    "ddpg": "agents.controller:DDPGController",
    "eddpg": "agents.controller:EDDPGController",
    "eddpg-motion": "agents.controller:EDDPGMotionController",
    "ddpg-strong": "agents.controller:DDPGStrongController",
    "eddpg-strong": "agents.controller:EDDPGStrongController",
}


@runtime_checkable
class Controller(Protocol):
    """What the harness calls on every controller. The optional hooks are the protocols
    below, each read only through the helper named in it."""

    def reset(self, perception: Perception, *, seed: int) -> None: ...

    def act(self, perception: Perception) -> np.ndarray: ...


@runtime_checkable
class UsesGroundTruth(Protocol):
    """A controller class handed the privileged perception (real obstacles only) when
    ``ground_truth`` is True (:func:`uses_ground_truth`)."""

    ground_truth: bool


@runtime_checkable
class ReportsProvenance(Protocol):
    """A controller that says what it loaded (e.g. weight hashes), recorded in the
    manifest and checked on resume (:func:`controller_provenance`)."""

    def provenance(self) -> dict[str, str]: ...


@runtime_checkable
class LoadsTrainingSeeds(Protocol):
    """A controller class that loads trained seeds: episode ``s`` runs
    ``names[s % len(names)]`` (:func:`training_seed_names`)."""

    @classmethod
    def training_seed_names(cls, **params: Any) -> list[str]: ...


@runtime_checkable
class NamesTrainingRuns(Protocol):
    """A controller class whose weights came from training-run folders, for the training
    curves (:func:`training_runs`)."""

    @classmethod
    def training_runs(cls, **params: Any) -> list[Path]: ...


@runtime_checkable
class NamesParameters(Protocol):
    """A controller class whose ``__init__`` takes ``**kwargs`` names its keyword
    parameters (:func:`parameters`)."""

    @classmethod
    def parameters(cls) -> list[str]: ...


def controller_provenance(controller: object) -> dict[str, str] | None:
    """The controller's ``provenance()`` record, or None without the hook."""
    return dict(controller.provenance()) if isinstance(controller, ReportsProvenance) else None


def training_seed_names(cls: type, params: dict[str, Any] | None = None) -> list[str] | None:
    """The training seeds a controller class loads with ``params``, or None without the
    hook."""
    if not isinstance(cls, LoadsTrainingSeeds):
        return None
    return list(cls.training_seed_names(**(params or {})))


def training_runs(cls: type, params: dict[str, Any] | None = None) -> list[Path]:
    """The training run folders behind a controller class's weights (none without the
    hook)."""
    if not isinstance(cls, NamesTrainingRuns):
        return []
    return [Path(r) for r in cls.training_runs(**(params or {}))]


def available() -> dict[str, str]:
    """Every controller name -> where it comes from (built-ins and installed plugins)."""
    return with_entry_points(BUILTINS, ENTRY_POINT_GROUP)


def resolve(spec: str) -> type:
    """The controller class for a name or a ``module:Class`` spec.

    A plugin module is imported only here, when the user names it.
    """
    return _check_class(spec, load_named(spec, BUILTINS.get(spec), ENTRY_POINT_GROUP,
                                         "controller", available))


def resolve_installed(spec: str) -> type | None:
    """The controller class of a built-in or entry-point name, for reading a run; None for
    a ``module:Class`` spec (a run folder names it, and reading a folder imports nothing
    it names) or a name that no longer resolves."""
    if ":" in spec:
        return None
    try:
        return resolve(spec)
    except BenchError:
        return None


def _check_class(spec: str, cls: Any) -> type:
    if not isinstance(cls, type) or not all(callable(getattr(cls, m, None))
                                            for m in ("reset", "act")):
        raise BenchError(f"controller {spec!r} is not a controller class "
                         "(needs reset(perception, *, seed) and act(perception))")
    return cls


def parameters(cls: type) -> list[str] | None:
    """A controller class's keyword parameters: its ``parameters()`` classmethod, else
    the named parameters of ``__init__``; None when it takes ``**kwargs`` it does not name."""
    if isinstance(cls, NamesParameters):
        return list(cls.parameters())
    sig = inspect.signature(cls)  # the constructor, without self
    ps = list(sig.parameters.values())
    if any(p.kind is p.VAR_KEYWORD for p in ps):
        return None
    return [p.name for p in ps if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def make_controller(spec: str, **params: Any) -> Controller:
    """Instantiate a controller by name or ``module:Class`` with keyword parameters; an
    unknown parameter is an error listing the valid ones."""
    cls = resolve(spec)
    valid = parameters(cls)
    if valid is not None:
        check_parameters("controller", spec, params, valid)
    try:
        return cls(**params)
    except TypeError as e:
        raise BenchError(f"controller {spec!r}: bad parameters {sorted(params)}: {e}") from e


def uses_ground_truth(controller: object) -> bool:
    """Whether the controller is handed the privileged perception."""
    return isinstance(controller, UsesGroundTruth) and bool(controller.ground_truth)
