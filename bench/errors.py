"""User-facing errors: the CLI prints them as one line and exits with status 2."""

from __future__ import annotations

from collections.abc import Iterable


class BenchError(Exception):
    """A problem with the user's input (file, name, value) rather than a bug."""


class UnknownNameError(BenchError, ValueError):
    """An unknown name; the message lists the valid ones."""

    def __init__(self, kind: str, name: str, valid: Iterable[str]) -> None:
        self.kind, self.name, self.valid = kind, name, sorted(valid)
        super().__init__(f"unknown {kind} {name!r}; valid: {', '.join(self.valid)}")
