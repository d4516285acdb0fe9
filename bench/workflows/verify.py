"""``bench verify``: rerun a committed reference, or a slice of it, and compare row by row.

The rerun uses the suite the reference's manifest records (its controllers are built-in
names or plugins this install provides; nothing is imported from the folder), narrowed to
the controllers, levels and first episodes asked for, and run into a folder of its own.
Every column but the timing ones must be equal to the last bit; a difference is reported
per column (how many rows, and the first cells), which is what a user runs to learn that
their machine reproduces the committed numbers.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import pandas as pd

from bench.errors import BenchError
from bench.harness.manifest import RunManifest
from bench.harness.rows import DERIVED_COLUMNS, TIMING_COLUMNS
from bench.harness.runner import run_suite
from bench.harness.store import EPISODES_CSV as EPISODES
from bench.harness.store import MANIFEST, refuse_links
from bench.harness.suite import Suite

KEYS = ("controller", "level", "episode")
REFERENCES = Path(__file__).resolve().parents[2] / "results" / "reference"


@dataclass
class Difference:
    column: str
    rows: int  # rows whose cell differs
    examples: list[tuple[str, str, int, str, str]]  # (controller, level, episode, ref, got)


@dataclass
class Verdict:
    reference: Path
    rows: int  # rows compared
    columns: int  # columns compared
    differences: list[Difference] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)  # columns not compared, and why

    @property
    def equal(self) -> bool:
        return not self.differences


def reference_dir(suite: str | None, ref: Path | None) -> Path:
    """The reference folder: ``ref``, or the committed ``results/reference/<suite>``."""
    if ref is not None:
        return ref
    if suite is None:
        raise BenchError("bench verify: name a committed reference (--suite NAME) or a run "
                         "folder (--ref DIR)")
    path = REFERENCES / suite
    if not (path / MANIFEST).is_file():
        known = sorted(p.name for p in REFERENCES.glob("*") if (p / MANIFEST).is_file())
        raise BenchError(f"no committed reference for suite {suite!r}; valid: "
                         f"{', '.join(known) or 'none in this checkout'} (or pass --ref DIR)")
    return path


def sliced(suite: Suite, controllers: list[str] | None, levels: list[str] | None,
           episodes: int | None) -> Suite:
    """The reference's suite narrowed to a slice of its cells and first episodes."""
    if episodes is not None and not (1 <= episodes <= suite.episodes):
        raise BenchError(f"--episodes must be in 1..{suite.episodes} (the reference's), got "
                         f"{episodes}")
    s = suite.with_overrides(episodes=episodes)
    if controllers is not None:
        names = [c.name for c in suite.controllers]
        bad = [c for c in controllers if c not in names]
        if bad:
            raise BenchError(f"controller {bad[0]!r} is not in the reference; valid: "
                             f"{', '.join(names)}")
        s = s.with_overrides(controllers=controllers)
    if levels is not None:
        s = replace(s, levels=tuple(s.level(lb) for lb in levels))
    return s


def _cell(v: object) -> str:
    return "" if isinstance(v, float) and math.isnan(v) else str(v)


def compare(ref: pd.DataFrame, got: pd.DataFrame, *, derived: bool,
            examples: int = 5) -> tuple[int, list[Difference], list[str]]:
    """Row-by-row comparison of ``got`` with the reference rows of the same cells."""
    skip = [c for c in TIMING_COLUMNS if c in ref.columns]
    notes = [f"{', '.join(skip)}: wall-clock, never compared"] if skip else []
    if not derived:
        skip += [c for c in DERIVED_COLUMNS if c in ref.columns]
        notes.append(f"{', '.join(DERIVED_COLUMNS)}: the slice lacks a clean level they "
                     "are paired with")
    ref = ref.set_index(list(KEYS))
    got = got.set_index(list(KEYS))
    missing = got.index.difference(ref.index)
    if len(missing):
        c, lv, ep = missing[0]
        raise BenchError(f"the reference has no row for {c} / {lv} / episode {ep}: it is not "
                         "the run this slice reruns")
    ref = ref.loc[got.index]
    cols = [c for c in ref.columns if c not in skip]
    if sorted(cols) != sorted(c for c in got.columns if c not in skip):
        raise BenchError("the reference's columns are not this version's: "
                         f"{sorted(set(cols) ^ set(got.columns) - set(skip))[:5]}")
    diffs = []
    for c in cols:
        a, b = ref[c], got[c]
        same = (a == b) | (a.isna() & b.isna())
        if not same.all():
            bad = same.index[~same.to_numpy()]
            diffs.append(Difference(c, len(bad), [
                (str(k[0]), str(k[1]), int(k[2]), _cell(a[k]), _cell(b[k]))
                for k in bad[:examples]]))
    return len(cols), diffs, notes


def verify(ref_dir: Path, *, controllers: list[str] | None = None,
           levels: list[str] | None = None, episodes: int | None = None,
           workers: int | None = None, out: Path | None = None,
           progress: bool = True) -> Verdict:
    """Rerun the slice of ``ref_dir`` and compare it with the committed rows."""
    if not (ref_dir / MANIFEST).is_file() or not (ref_dir / EPISODES).is_file():
        raise BenchError(f"{ref_dir} is not a run folder (no {MANIFEST} and {EPISODES})")
    refuse_links(ref_dir)
    if out is not None and out.exists() and any(out.iterdir()):
        raise BenchError(f"--out {out} is not empty: the rerun goes into a new or empty "
                         "folder (never over a run, the reference least of all)")
    manifest = RunManifest.load(ref_dir / MANIFEST)
    suite = sliced(manifest.suite, controllers, levels, episodes)
    clean = {manifest.suite.clean_of(lv) for lv in suite.levels} - {None}
    derived = clean <= {lv.label for lv in suite.levels}
    with tempfile.TemporaryDirectory(prefix="bench-verify-") as tmp:
        run_dir = out if out is not None else Path(tmp) / "run"
        run_suite(suite, run_dir, workers=workers, force=True, progress=progress,
                  argv=["bench", "verify", str(ref_dir)])
        got = pd.read_csv(run_dir / EPISODES, keep_default_na=False, na_values=[""])
    ref = pd.read_csv(ref_dir / EPISODES, keep_default_na=False, na_values=[""])
    ncols, diffs, notes = compare(ref, got, derived=derived)
    return Verdict(ref_dir, len(got), ncols, diffs, notes)


def render(v: Verdict) -> str:
    """The verdict as the command prints it."""
    head = (f"bench verify: {v.rows} rows x {v.columns} columns against {v.reference}: ")
    lines = []
    if v.equal:
        lines.append(head + "0 differing cells")
    else:
        cells = sum(d.rows for d in v.differences)
        lines.append(head + f"{cells} differing cells in {len(v.differences)} columns")
        lines.append("| column | rows | first (controller, level, episode): reference -> rerun |")
        lines.append("|---|---|---|")
        for d in v.differences:
            ex = "; ".join(f"{c}, {lv}, {ep}: {a} -> {b}" for c, lv, ep, a, b in d.examples)
            lines.append(f"| {d.column} | {d.rows} | {ex} |")
    lines += [f"not compared: {n}" for n in v.skipped]
    return "\n".join(lines)
