"""Loading code by name: ``module:attr`` specs and entry points, imported only when asked.

The harness names its plugins (planners, agents, third-party packages) by string and
never imports them at module level; this is the one place that turns a name into code.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Iterable
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from bench.errors import BenchError, UnknownNameError


def plugin_entry_points(group: str) -> dict[str, EntryPoint]:
    """Installed entry points of ``group``, by name."""
    return {ep.name: ep for ep in entry_points(group=group)}


def load_object(spec: str, what: str = "object") -> Any:
    """The attribute ``attr`` of ``module`` for ``spec = "module:attr"``; one-line errors."""
    mod_name, _, attr = spec.partition(":")
    if not mod_name or not attr:
        raise BenchError(f"{what} spec {spec!r} must be a name or 'module:Class'")
    try:
        mod = importlib.import_module(mod_name)
    except Exception as e:
        raise BenchError(f"{what} {spec!r}: cannot import module {mod_name!r}: {e}") from e
    obj = getattr(mod, attr, None)
    if obj is None:
        raise BenchError(f"{what} {spec!r}: module {mod_name!r} has no attribute {attr!r}")
    return obj


def load_entry_point(ep: EntryPoint, what: str) -> Any:
    try:
        return ep.load()
    except Exception as e:  # a broken plugin must not look like a bug in the harness
        raise BenchError(f"{what} plugin {ep.name!r} ({ep.value}) failed to load: {e}") from e


def with_entry_points(builtins: dict[str, str], group: str) -> dict[str, str]:
    """Every name of a registry -> where it comes from: the built-ins, then each installed
    entry point of ``group`` that does not shadow one."""
    names = dict(builtins)
    for name, ep in plugin_entry_points(group).items():
        names.setdefault(name, ep.value)
    return names


def load_named(spec: str, builtin: Any, group: str, what: str,
               valid: Callable[[], Iterable[str]]) -> Any:
    """What a registry name or spec stands for: the ``builtin`` (an object, or a
    ``module:attr`` target to import) when there is one, else the entry point of
    ``group`` named ``spec``, else ``spec`` itself as ``module:attr``. A plain name that is
    none of these is an :class:`UnknownNameError` listing ``valid()``."""
    if builtin is not None:
        return load_object(builtin, what) if isinstance(builtin, str) else builtin
    if ":" not in spec:
        ep = plugin_entry_points(group).get(spec)
        if ep is None:
            raise UnknownNameError(what, spec, valid())
        return load_entry_point(ep, what)
    return load_object(spec, what)


def keyword_parameters(cls: type) -> dict[str, Any]:
    """A class's keyword parameters (from its ``__init__``) and their defaults."""
    sig = inspect.signature(cls)
    return {p.name: p.default for p in sig.parameters.values()
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
