"""User-facing errors: the CLI prints them as one line and exits with status 2."""

from __future__ import annotations

from collections.abc import Iterable


class BenchError(Exception):
    """A problem with the user's input (file, name, value) rather than a bug."""


class UnknownNameError(BenchError, ValueError):
    """An unknown name; the message lists the valid ones."""

    def __init__(self, kind: str, name: str, valid: Iterable[str]) -> None:
        self.kind, self.name, self.valid = kind, name, sorted(valid)
        said = repr(name) if len(repr(name)) <= 100 else f"{repr(name)[:100]}..."
        super().__init__(f"unknown {kind} {said}; valid: {', '.join(self.valid)}")


class UnknownParameterError(BenchError, ValueError):
    """Parameters a plugin (controller, attack, defense) does not take; the message lists
    the ones it does. Every registry raises this one type for that mistake."""

    def __init__(self, kind: str, spec: str, bad: Iterable[str], valid: Iterable[str]) -> None:
        self.kind, self.spec, self.bad, self.valid = kind, spec, sorted(bad), list(valid)
        super().__init__(f"{kind} {spec!r}: unknown parameter(s) {self.bad}; valid: "
                         f"{', '.join(self.valid) or '(none)'}")


def check_parameters(kind: str, spec: str, given: Iterable[str], valid: Iterable[str]) -> None:
    """Raise :class:`UnknownParameterError` for any of ``given`` not in ``valid``."""
    valid = list(valid)
    bad = set(given) - set(valid)
    if bad:
        raise UnknownParameterError(kind, spec, bad, valid)


class SuiteMismatchError(BenchError):
    """A run folder holds a run of another suite than the one asked for (resume refused)."""
