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
}


@runtime_checkable
class Controller(Protocol):
    """What the harness calls on every controller. Optional hooks, each found only through
    the helper named beside it:

    - ``ground_truth: bool`` class attribute: handed the privileged perception
      (:func:`uses_ground_truth`);
    - ``provenance() -> dict[str, str]``: what the controller loaded (e.g. weight hashes),
      recorded in the manifest and checked on resume (:func:`controller_provenance`);
    - ``training_seed_names(**params) -> list[str]`` classmethod: the training seeds it
      loads, episode ``s`` running ``names[s % len(names)]`` (:func:`training_seed_names`);
    - ``training_runs(**params) -> list[Path]`` classmethod: the run folders its weights
      came from, for the training curves (:func:`training_runs`);
    - ``parameters() -> list[str]`` classmethod: its keyword parameters, when ``__init__``
      takes ``**kwargs`` (:func:`parameters`).
    """

    def reset(self, perception: Perception, *, seed: int) -> None: ...

    def act(self, perception: Perception) -> np.ndarray: ...


def controller_provenance(controller: object) -> dict[str, str] | None:
    """The controller's ``provenance()`` record, or None without the hook."""
    hook = getattr(controller, "provenance", None)
    return dict(hook()) if callable(hook) else None


def training_seed_names(cls: type, params: dict[str, Any] | None = None) -> list[str] | None:
    """The training seeds a controller class loads with ``params``, or None without the
    hook."""
    hook = getattr(cls, "training_seed_names", None)
    return list(hook(**(params or {}))) if callable(hook) else None


def training_runs(cls: type, params: dict[str, Any] | None = None) -> list[Path]:
    """The training run folders behind a controller class's weights (none without the
    hook)."""
    hook = getattr(cls, "training_runs", None)
    return [Path(r) for r in hook(**(params or {}))] if callable(hook) else []


def available() -> dict[str, str]:
    """Every controller name -> where it comes from (built-ins and installed plugins)."""
    return with_entry_points(BUILTINS, ENTRY_POINT_GROUP)


def resolve(spec: str) -> type:
    """The controller class for a name or a ``module:Class`` spec.

    A plugin module is imported only here, when the user names it.
    """
    return _check_class(spec, load_named(spec, BUILTINS.get(spec), ENTRY_POINT_GROUP,
                                         "controller", available))


def _check_class(spec: str, cls: Any) -> type:
    if not isinstance(cls, type) or not all(callable(getattr(cls, m, None))
                                            for m in ("reset", "act")):
        raise BenchError(f"controller {spec!r} is not a controller class "
                         "(needs reset(perception, *, seed) and act(perception))")
    return cls


def parameters(cls: type) -> list[str] | None:
    """A controller class's keyword parameters: its ``parameters()`` classmethod, else
    the named parameters of ``__init__``; None when it takes ``**kwargs`` it does not name."""
    hook = getattr(cls, "parameters", None)
    if callable(hook):
        return list(hook())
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
    return bool(getattr(controller, "ground_truth", False))
