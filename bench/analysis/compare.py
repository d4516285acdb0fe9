"""A run beside a reference run of the same cells: ``bench report RUN --with REF``.

Comparing a new controller should not cost a rerun of every baseline. A reference run
(``results/reference/aoi`` ships with the repository) is merged with the user's run when
it covers the same cells: the same base seed and env, every level of the run (same
attack and parameters) and at least as many episodes. Episode ``i`` then has the same
seed in both, so paired differences stay paired. A reference whose RL controllers were
run with other weights than the ones installed now (retrained since) is refused: one
table never mixes two agents.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bench.analysis.report import load_episodes, load_manifest
from bench.errors import BenchError
from bench.harness.controllers import controller_provenance, make_controller
from bench.harness.manifest import MergedFrom, RunManifest
from bench.harness.provenance import same_weights
from bench.harness.suite import ControllerEntry, Suite

if TYPE_CHECKING:
    import pandas as pd


def _cells(suite: Suite) -> tuple[int, int, dict[str, Any], dict[str, Any]]:
    levels = {lv.label: (lv.attack, lv.params) for lv in suite.levels}
    return suite.seed, suite.episodes, suite.env, levels


def current_weights(manifest: RunManifest) -> dict[str, Any]:
    """What the run's RL controllers would report of their weights now (``provenance``)."""
    recorded = manifest.controller_provenance or {}
    now: dict[str, Any] = {}
    for c in manifest.suite.controllers:
        if c.name not in recorded:
            continue
        if ":" in c.spec:  # reading a folder imports nothing it names
            raise BenchError(f"cannot check the weights {c.name!r} was run with: its spec "
                             f"{c.spec!r} names a module, which reading a run never imports")
        try:
            ctrl = make_controller(c.spec, **c.params)
        except BenchError as e:
            raise BenchError(f"cannot check the weights {c.name!r} was run with: {e}") from e
        now[c.name] = controller_provenance(ctrl)
    return now


def check_covers(run: RunManifest, ref: RunManifest, ref_dir: Path) -> None:
    """Refuse, with the reason, a reference whose episodes are not paired with the run's."""
    seed, episodes, env, levels = _cells(run.suite)
    rseed, repisodes, renv, rlevels = _cells(ref.suite)
    if seed != rseed or episodes > repisodes:
        raise BenchError(f"{ref_dir} has other seeds (base seed {rseed}, {repisodes} episodes "
                         f"per cell) than this run (base seed {seed}, {episodes}): its "
                         "episodes are not paired with yours")
    if env != renv:
        raise BenchError(f"{ref_dir} ran another env ({renv or 'defaults'}) than this run "
                         f"({env or 'defaults'})")
    for label, cell in levels.items():
        if rlevels.get(label) != cell:
            raise BenchError(f"{ref_dir} has no level {label!r} with attack {cell[0]} "
                             f"{cell[1]}: it is another suite (levels: {', '.join(rlevels)})")
    recorded = ref.controller_provenance or {}
    changed = sorted(k for k, v in current_weights(ref).items()
                     if not same_weights(recorded.get(k), v))
    if changed:
        raise BenchError(f"{ref_dir} was run with other weights for {', '.join(changed)} than "
                         "the ones installed now (retrained since?): rerun the reference "
                         f"with --force, or compare against a run of these weights")


def merge_runs(run_dir: Path, refs: list[Path]) -> tuple[pd.DataFrame, RunManifest]:
    """The run's rows plus each reference's rows for the controllers the run lacks, on the
    run's levels and episodes; and the merged manifest the tables read."""
    import pandas as pd

    man = load_manifest(run_dir)
    if man is None:
        raise BenchError(f"{run_dir} has no manifest.json with its suite: cannot pair it")
    frames, entries = [load_episodes(run_dir)], list(man.suite.controllers)
    names = {c.name for c in entries}
    _, episodes, _, levels = _cells(man.suite)
    prov = dict(man.controller_provenance or {})
    privileged = set(man.privileged_controllers)
    sources = [MergedFrom(str(run_dir), man.suite_hash, man.git_commit)]
    base: list[ControllerEntry] = []
    for ref_dir in refs:
        ref = load_manifest(ref_dir)
        if ref is None:
            raise BenchError(f"{ref_dir} has no manifest.json: not a 'bench run' folder")
        check_covers(man, ref, ref_dir)
        take = [c for c in ref.suite.controllers if c.name not in names]
        skip = sorted(names & {c.name for c in ref.suite.controllers})
        if skip:
            print(f"bench report: {', '.join(skip)}: this run's rows, not {ref_dir}'s",
                  file=sys.stderr)
        df = load_episodes(ref_dir)
        keep = (df["controller"].isin([c.name for c in take]) & df["level"].isin(levels)
                & (df["episode"] < episodes))
        frames.append(df[keep])
        base += take
        names |= {c.name for c in take}
        prov.update({k: v for k, v in (ref.controller_provenance or {}).items()
                     if k in {c.name for c in take}})
        privileged |= set(ref.privileged_controllers) & names
        sources.append(MergedFrom(str(ref_dir), ref.suite_hash, ref.git_commit))
    merged = pd.concat(frames, ignore_index=True)
    manifest = replace(man, suite=replace(man.suite, controllers=(*base, *entries)),
                       controller_provenance=prov, privileged_controllers=sorted(privileged),
                       episodes=len(merged), merged_from=sources)
    return merged, manifest
