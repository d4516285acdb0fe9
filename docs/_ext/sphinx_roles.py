"""Griffe extension for the docs site: the docstrings' Sphinx roles (``:class:`X```,
``:func:``, ``:mod:``, ``:data:``, ``:meth:``, ``:attr:``) rendered as links.

mkdocstrings renders docstrings as Markdown and leaves Sphinx roles as raw text. A role
naming an object the site documents once (a ``::: path`` line of one page of ``docs/``)
becomes a cross-reference to it; any other becomes inline code, so no link dangles or
has two targets.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import griffe

ROLE = re.compile(r":(?:class|func|mod|data|meth|attr|obj|exc):`~?([^`]+)`")
DOCS = Path(__file__).resolve().parents[1]


def documented() -> dict[str, str]:
    """Each object documented on exactly one page (a ``::: path`` there, or a member of
    one), by path and by last name -> its path."""
    pages = [set(re.findall(r"^::: ([\w.]+)", f.read_text(), flags=re.M))
             for f in sorted(DOCS.glob("*.md"))]

    def homes(path: str) -> int:
        return sum(any(path == q or path.startswith(q + ".") for q in page) for page in pages)

    paths = sorted(p for page in pages for p in page if homes(p) == 1)
    out = {p: p for p in paths}
    for p in paths:
        out.setdefault(p.rsplit(".", 1)[-1], p)
    return out


class SphinxRoles(griffe.Extension):
    def __init__(self) -> None:
        self.targets = documented()

    def _link(self, m: re.Match[str]) -> str:
        name = m.group(1)
        short = name.rsplit(".", 1)[-1]
        target = self.targets.get(name) or self.targets.get(short)
        return f"[`{short}`][{target}]" if target else f"`{name}`"

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = ROLE.sub(self._link, obj.docstring.value)
