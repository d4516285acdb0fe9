"""Value checks shared by every layer's strict configuration (env, attacks, suites, training).

Each failure names the parameter and its value and says what is valid, in one line.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import yaml

MAX_QUOTE = 100  # characters of a value an error message quotes
MAX_YAML_BYTES = 1 << 20  # a suite or recipe file larger than this is refused


def is_int(v: Any) -> bool:
    """An integer (numpy's too), not a bool (YAML's ``yes`` must not pass as 1)."""
    return isinstance(v, numbers.Integral) and not isinstance(v, bool) and \
        type(v).__name__ != "bool_"


def is_number(v: Any) -> bool:
    """A finite real number (numpy's scalars too), not a bool."""
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and \
        type(v).__name__ != "bool_" and math.isfinite(v)


def quote(value: Any) -> str:
    """``repr(value)``, cut to :data:`MAX_QUOTE` characters (a 10 MB name must not make a
    10 MB error line)."""
    text = repr(value)
    return text if len(text) <= MAX_QUOTE else f"{text[:MAX_QUOTE]}... ({len(text)} chars)"


def check(ok: bool, prefix: str, name: str, value: Any, why: str,
          error: type[Exception] = ValueError) -> None:
    """Raise ``error("<prefix> <name>=<value> is invalid: <why>")`` unless ``ok``."""
    if not ok:
        raise error(f"{prefix} {name}={quote(value)} is invalid: {why}")


class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` without aliases (``*a``: a few lines of them expand to gigabytes)
    and without duplicate keys (YAML lets the last one win, silently)."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            raise yaml.composer.ComposerError(None, None, "aliases (*name) are not allowed",
                                              mark)
        return super().compose_node(parent, index)

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        seen: list[Any] = []
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {quote(key)}", key_node.start_mark)
            seen.append(key)
        return super().construct_mapping(node, deep)


def load_yaml(text: str) -> Any:
    """YAML as data only: the safe loader, no aliases, no duplicate keys, at most
    :data:`MAX_YAML_BYTES`. Raises ``yaml.YAMLError`` (or ``ValueError`` for the size)."""
    if len(text) > MAX_YAML_BYTES:
        raise ValueError(f"larger than {MAX_YAML_BYTES} bytes ({len(text)})")
    loader = _StrictLoader(text)  # what yaml.safe_load does, with the stricter loader
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()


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
