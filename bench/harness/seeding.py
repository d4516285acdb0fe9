"""The seeding of one episode: every generator an episode may draw from, seeded from the
episode's seed and nothing else, so its row does not depend on which worker ran it or
what ran there before.

:class:`EpisodeSeeding` is the one place that decides what is seeded:

- the env, the attack and the controller draw from generators seeded by ``reset(seed=...)``
  (Gymnasium's ``np_random``; each plugin's own ``numpy`` generator) -- not here;
- a careless plugin's global generators are seeded here: Python's ``random``, numpy's
  legacy global state, and torch's default generator, now if torch is already imported,
  else at the moment the episode imports it (a plugin that imports torch lazily inside
  ``act`` would otherwise draw unseeded in a fresh worker's first episode; importing torch
  up front costs 2-3 s per worker for suites that never use it). The import hook lives
  only while the context is open.
- OMPL's global generator: ``planners.rrtstar`` seeds it in its own ``reset``.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import random
import sys
from types import TracebackType
from typing import Any

import numpy as np


class _SeedTorchOnImport(importlib.abc.MetaPathFinder):
    """Seeds torch with ``seed`` right after it is imported."""

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self.busy = False  # while asking the real finders, do not answer ourselves

    def find_spec(self, fullname: str, path: Any, target: Any = None) -> Any:
        if fullname != "torch" or self.busy:
            return None
        self.busy = True
        try:
            spec = importlib.util.find_spec(fullname)
        finally:
            self.busy = False
        if spec is None or spec.loader is None:
            return spec
        run, seed = spec.loader.exec_module, self.seed

        def exec_and_seed(module: Any) -> None:
            run(module)
            module.manual_seed(seed)

        spec.loader.exec_module = exec_and_seed  # type: ignore[method-assign]
        return spec


class EpisodeSeeding:
    """``with EpisodeSeeding(seed):`` seeds the global generators for one episode (see the
    module docstring for what, and why)."""

    def __init__(self, seed: int) -> None:
        self.seed = int(seed)
        self._hook: _SeedTorchOnImport | None = None

    def __enter__(self) -> EpisodeSeeding:
        random.seed(self.seed)
        np.random.seed(self.seed % 2**32)  # noqa: NPY002 (the legacy global state, on purpose)
        torch = sys.modules.get("torch")
        if torch is not None:
            torch.manual_seed(self.seed)
        else:
            self._hook = _SeedTorchOnImport(self.seed)
            sys.meta_path.insert(0, self._hook)
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._hook is not None and self._hook in sys.meta_path:
            sys.meta_path.remove(self._hook)
        self._hook = None
