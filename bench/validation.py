"""Value checks shared by every layer's strict configuration (env, attacks, suites, training).

Each failure names the parameter and its value and says what is valid, in one line.
"""

from __future__ import annotations

import math
from typing import Any


def is_int(v: Any) -> bool:
    """An integer, not a bool (YAML's ``yes`` must not pass as 1)."""
    return isinstance(v, int) and not isinstance(v, bool)


def is_number(v: Any) -> bool:
    """A finite int or float, not a bool."""
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def check(ok: bool, prefix: str, name: str, value: Any, why: str,
          error: type[Exception] = ValueError) -> None:
    """Raise ``error("<prefix> <name>=<value> is invalid: <why>")`` unless ``ok``."""
    if not ok:
        raise error(f"{prefix} {name}={value!r} is invalid: {why}")


def record_version(data: dict[str, Any], newest: int, source: str,
                   key: str = "schema_version") -> int:
    """The schema version of a record read from disk (1 when it has none, as every record
    written before versions were); a version this code does not know is a one-line
    ``BenchError``."""
    from bench.errors import BenchError

    version = data.get(key, 1)
    if not is_int(version) or not 1 <= version <= newest:
        raise BenchError(f"{source} has {key} {version!r}; this aoi-bench reads up to "
                         f"{newest}: upgrade it")
    return int(version)
