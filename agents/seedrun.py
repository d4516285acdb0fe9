"""One answer to "is this training seed an agent?", for the loader, the trainer, the
studies and the report alike.

A seed's run folder (``<root>/seed<k>``) is :attr:`SeedState.DONE` when its training card
says the run completed and was not interrupted, and its actor weights are there; it is
:attr:`SeedState.TODO` when neither card nor weights exist; anything in between is
:attr:`SeedState.PARTIAL` (still training, interrupted, a corrupt card, a card that does
not say it completed, a card without weights or weights without a card). Only a done
seed is loaded; every other one is trained (again) by ``bench train``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

from agents.checkpoint import ACTOR_FILE, CARD_FILE


class SeedState(StrEnum):
    DONE = "done"  # a complete, uninterrupted card and its weights: an agent
    PARTIAL = "partial"  # something of a run, not an agent: trained again
    TODO = "todo"  # nothing of a run


@dataclass(frozen=True)
class SeedRun:
    """One training seed's run folder."""

    folder: Path

    @property
    def name(self) -> str:
        return self.folder.name

    @property
    def index(self) -> int | None:
        """k of a ``seed<k>`` folder (None for another name)."""
        k = self.name[4:]
        return int(k) if self.name.startswith("seed") and k.isdigit() else None

    def card(self) -> dict[str, Any] | None:
        """The training card, or None when it is missing or cannot be read."""
        try:
            card = json.loads((self.folder / CARD_FILE).read_text())
        except (OSError, ValueError):
            return None
        return card if isinstance(card, dict) else None

    def state(self) -> SeedState:
        has_card = (self.folder / CARD_FILE).exists()
        has_weights = (self.folder / ACTOR_FILE).exists()
        if not (has_card or has_weights):
            return SeedState.TODO
        card = self.card() if has_card and has_weights else None
        if card is not None and card.get("complete") is True and not card.get("interrupted"):
            return SeedState.DONE
        return SeedState.PARTIAL


def seed_runs(root: Path) -> list[SeedRun]:
    """Every ``seed<k>`` folder under ``root``, by k."""
    runs = [SeedRun(p) for p in Path(root).glob("seed*") if p.is_dir()]
    return sorted((r for r in runs if r.index is not None), key=lambda r: r.index or 0)


def trained(root: Path) -> list[SeedRun]:
    """The done seeds under ``root``, by k: what a controller loads, in its order."""
    return [r for r in seed_runs(root) if r.state() is SeedState.DONE]
