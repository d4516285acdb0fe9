"""Suite entries -- controllers, defenses, attack levels -- and their validation.

Each parser takes one YAML entry and returns a frozen dataclass or raises a one-line
:class:`BenchError` naming the key (see :mod:`bench.harness.suite` for the schema).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from bench.env.attacks import make_attack, resolve_attack
from bench.env.config import make_config
from bench.errors import BenchError, UnknownNameError
from bench.harness.controllers import available
from bench.harness.defenses import make_defense, resolve_defense
from bench.validation import check, is_number, quote

NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}$")  # no "/", no leading "."
NAME_RULE = "must be 1-64 letters, digits, '_', '.', '+', '-', starting alphanumeric"
SPEC_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*(:[A-Za-z_][A-Za-z0-9_]*)?$|^[A-Za-z0-9_.+-]+$")

CONTROLLER_KEYS = ("name", "spec", "params", "defense")
DEFENSE_KEYS = ("name", "spec", "params")
LEVEL_KEYS = ("label", "attack", "params", "intensity", "description", "env")


@dataclass(frozen=True)
class DefenseEntry:
    """One defense: ``name`` labels the cells, ``spec`` finds the class."""

    name: str
    spec: str
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ControllerEntry:
    """One controller column: ``name`` labels the rows, ``spec`` finds the class; with a
    ``defense``, the perception it gets is filtered by that defense first."""

    name: str
    spec: str
    params: dict[str, Any] = field(default_factory=dict)
    defense: DefenseEntry | None = None

    @property
    def defense_name(self) -> str:
        return "none" if self.defense is None else self.defense.name


@dataclass(frozen=True)
class Level:
    """One attack level: an attack kind (or ``none``), its parameters, a numeric intensity."""

    label: str
    attack: str  # "none", an attack name or a module:Class spec (bench.env.attacks)
    params: dict[str, Any] = field(default_factory=dict)
    intensity: float = 0.0
    description: str = ""
    env: dict[str, Any] = field(default_factory=dict)  # overrides on top of the suite's env

    @property
    def attack_name(self) -> str | None:
        return None if self.attack == "none" else self.attack

    def env_kwargs(self) -> dict[str, Any]:
        return {"attack": self.attack_name, "attack_params": dict(self.params)}


def _env_ok(env: dict[str, Any], where: str) -> None:
    if "attack" in env or "attack_params" in env:
        raise BenchError(f"{where}: attacks belong in a level's 'attack', not in 'env'")
    try:
        make_config(**env)
    except (ValueError, TypeError) as e:
        raise BenchError(f"{where}: {e}") from e


def _controller(c: Any, where: str, plugins: bool = True) -> ControllerEntry:
    if isinstance(c, str):
        c = {"spec": c}
    if not isinstance(c, dict):
        raise BenchError(f"{where}: must be a controller name or a mapping with keys "
                         f"{', '.join(CONTROLLER_KEYS)}")
    _keys(c, CONTROLLER_KEYS, where)
    if "name" not in c and "spec" not in c:
        raise BenchError(f"{where}: needs 'name' (or 'spec')")
    spec = _spec(c.get("spec", c.get("name")), where, "spec", "a controller")
    if plugins and ":" not in spec and spec not in available():
        raise UnknownNameError("controller", spec, available())
    name = _entry_name(c, spec, where)
    params = c.get("params") or {}
    _check(isinstance(params, dict) and all(isinstance(k, str) for k in params),
           f"{where}.params", "must be a mapping of parameter names to values", params)
    defense = _defense(c["defense"], f"{where}.defense", plugins) if "defense" in c else None
    if defense is not None:
        name = f"{name}+{defense.name}"
    return ControllerEntry(name=name, spec=spec, params=dict(params), defense=defense)


def _defense(d: Any, where: str, plugins: bool = True) -> DefenseEntry | None:
    """A defense entry: ``none`` (None), a name / ``module:Class``, or a mapping; with
    ``plugins`` its class is loaded and built with its parameters."""
    if d is None or d == "none":
        return None
    if isinstance(d, str):
        d = {"spec": d}
    if not isinstance(d, dict):
        raise BenchError(f"{where}: must be a defense name or a mapping with keys "
                         f"{', '.join(DEFENSE_KEYS)}")
    _keys(d, DEFENSE_KEYS, where)
    spec = _spec(d.get("spec", d.get("name")), where, "spec", "a defense")
    name = _entry_name(d, spec, where)
    params = d.get("params") or {}
    _check(isinstance(params, dict), f"{where}.params", "must be a mapping", params)
    if plugins:
        _resolves(spec, "defense", where, resolve_defense)
        try:
            make_defense(spec, **params)
        except (ValueError, TypeError) as e:
            raise BenchError(f"{where}: {e}") from e
        except Exception as e:  # a plugin's constructor may raise anything
            raise BenchError(f"{where}: defense {spec!r} cannot be built: "
                             f"{type(e).__name__}: {quote(str(e))[1:-1]}") from e
    return DefenseEntry(name=name, spec=spec, params=dict(params))


def _level(lv: Any, where: str, plugins: bool = True) -> Level:
    if not isinstance(lv, dict):
        raise BenchError(f"{where}: must be a mapping with keys {', '.join(LEVEL_KEYS)}")
    _keys(lv, LEVEL_KEYS, where)
    label = lv.get("label")
    if not (isinstance(label, str) and NAME_RE.match(label)):
        raise BenchError(f"suite: {where}.label={label!r} is invalid: {NAME_RULE}")
    where = f"level {label!r}"
    attack = lv.get("attack", "none")
    attack = "none" if attack is None else attack
    if attack != "none":
        _spec(attack, where, "attack", "an attack")
        if plugins:
            _resolves(attack, "attack", where, resolve_attack)
    params = lv.get("params") or {}
    _check(isinstance(params, dict), f"{where}.params", "must be a mapping", params)
    default: float | None = None  # a recorded level (no plugins) must hold its intensity
    if plugins:
        try:
            atk = make_attack(None if attack == "none" else attack, **params)
        except (ValueError, TypeError) as e:
            raise BenchError(f"{where}: {e}") from e
        except Exception as e:  # a plugin's constructor may raise anything
            raise BenchError(f"{where}: attack {attack!r} cannot be built: "
                             f"{type(e).__name__}: {quote(str(e))[1:-1]}") from e
        default = 0.0 if atk is None else float(getattr(atk, "n_phantoms", 1))
    intensity = lv.get("intensity", default)
    if intensity is None:
        raise BenchError(f"suite: {where}: a recorded level must hold its intensity")
    _check(is_number(intensity) and intensity >= 0, f"{where}.intensity",
           "must be a number >= 0", intensity)
    desc = lv.get("description", "")
    _check(isinstance(desc, str), f"{where}.description", "must be a string", desc)
    env = lv.get("env") or {}
    _check(isinstance(env, dict), f"{where}.env", "must be a mapping of env parameters", env)
    return Level(label=label, attack=attack, params=dict(params), intensity=float(intensity),
                 description=desc, env=dict(env))


def _spec(spec: Any, where: str, key: str, kind: str) -> str:
    """``spec`` if it is a well-formed name or ``module:Class``, else a one-line error."""
    if not (isinstance(spec, str) and SPEC_RE.match(spec)):
        raise BenchError(f"suite: {where}.{key}={spec!r} is invalid: must be {kind} name or "
                         "'module:Class'")
    return spec


def _resolves(spec: str, kind: str, where: str, resolve: Callable[[str], Any]) -> None:
    """Load the class ``spec`` names, an unknown name reported with where it was met."""
    try:
        resolve(spec)
    except UnknownNameError as e:
        raise UnknownNameError(f"{kind} in {where}", spec, e.valid) from e


def _entry_name(entry: dict[str, Any], spec: str, where: str) -> str:
    """An entry's label: its ``name``, else the spec's class (or plain) name."""
    name = entry.get("name", spec.rpartition(":")[2])
    if not (isinstance(name, str) and NAME_RE.match(name)):
        raise BenchError(f"suite: {where}.name={name!r} is invalid: {NAME_RULE}")
    return name


def _keys(d: dict, valid: tuple[str, ...], where: str) -> None:
    for k in d:
        if k not in valid:
            raise BenchError(f"{where}: unknown key {k!r}; valid: {', '.join(valid)}")


def _unique(names: list[str], what: str) -> None:
    seen: set[str] = set()
    for n in names:
        if n in seen:
            raise BenchError(f"duplicate {what} {n!r}")
        seen.add(n)


def _check(ok: bool, name: str, why: str, value: Any) -> None:
    check(ok, "suite:", name, value, why, BenchError)
