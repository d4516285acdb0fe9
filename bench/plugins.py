"""Loading code by name: ``module:attr`` specs and entry points, imported only when asked.

The harness names its plugins (planners, agents, third-party packages) by string and
never imports them at module level; this is the one place that turns a name into code.
"""

from __future__ import annotations

import importlib
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from bench.errors import BenchError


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
