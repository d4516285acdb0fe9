"""The paper's Table I, Fig. 3 and Fig. 4 regenerated into ``paper/`` (``bench paper``).

Runs the ``aoi`` suite's ``clean`` and ``paper`` levels (the paper's Sec. V attack: one
phantom kept on the optimal path) for the paper's three methods -- APF, Gaussian DDPG,
EDDPG -- and, as extra rows, both agents at the strong recipe (``ddpg-strong``,
``eddpg-strong``), from the shipped checkpoints, and prints our Table I beside the paper's. An agent
whose checkpoints are missing is skipped with the command that makes them, not a crash.
The run folder is kept (default ``results/paper-<suite hash>``, one per set of options);
running again with the same options resumes it, so regenerating the artifacts costs
nothing.
"""

from __future__ import annotations

import shutil
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from bench.analysis.figures import fig_training
from bench.analysis.report import generate, load_manifest, training_logs
from bench.errors import BenchError, SuiteMismatchError
from bench.harness.controllers import make_controller
from bench.harness.provenance import dirty_code
from bench.harness.runner import run_suite
from bench.harness.store import MANIFEST
from bench.harness.suite import ControllerEntry, Suite, load_suite

PAPER_CONTROLLERS = ("apf", "ddpg", "eddpg")
STRONG = ("ddpg-strong", "eddpg-strong")  # the paper's agents at the strong recipe: extra rows
BASELINES = ("oracle", "blind")
LEVELS = ("clean", "paper")


def paper_suite(episodes: int, baselines: bool) -> Suite:
    aoi = load_suite("aoi")
    names = PAPER_CONTROLLERS + STRONG + (BASELINES if baselines else ())
    s = aoi.with_overrides(episodes=episodes, controllers=list(names))
    # No quick section: aoi's names levels this suite does not have (and bench paper has
    # no --quick), and a manifest must read back as the suite it ran.
    return replace(s, name="paper", levels=tuple(s.level(lb) for lb in LEVELS), quick={})


def usable(suite: Suite) -> tuple[Suite, list[str]]:
    """The suite without the controllers that cannot be built here, and why each was cut."""
    keep, notes = [], []
    for c in suite.controllers:
        try:
            make_controller(c.spec, **c.params)
        except Exception as e:
            notes.append(f"skipping {c.name}: {' '.join(str(e).split())}")
            continue
        keep.append(c)
    if not keep:
        raise BenchError("no controller of the paper can be built here:\n  " + "\n  ".join(notes))
    return replace(suite, controllers=tuple(keep)), notes


def default_run_dir(suite: Suite) -> Path:
    """One run folder per set of options, so changing them never needs --force."""
    return Path("results") / f"paper-{suite.hash[:12]}"


def refuse_dirty(allow_dirty: bool) -> None:
    """``bench paper`` makes artifacts from committed code only, unless told otherwise."""
    dirty = dirty_code()
    if dirty and not allow_dirty:
        raise BenchError(f"bench paper: the working tree has uncommitted changes that can change "
                         f"results ({', '.join(dirty[:5])}{' ...' if len(dirty) > 5 else ''}); "
                         "commit them, or pass --allow-dirty to make artifacts marked as such")


def make_paper(*, episodes: int, baselines: bool, out: Path, run_dir: Path | None,
               workers: int | None, fig_episode: int, force: bool, progress: bool,
               argv: list[str] | None = None, allow_dirty: bool = False) -> dict[str, Any]:
    """Run (or resume) the paper's cells and copy Table I, Fig. 3, Fig. 4 into ``out``."""
    if episodes < 1:
        raise BenchError(f"--episodes must be >= 1, got {episodes}")
    if not 0 <= fig_episode < episodes:
        raise BenchError(f"--fig-episode {fig_episode} is not an episode of this run "
                         f"(0..{episodes - 1})")
    refuse_dirty(allow_dirty)
    suite, notes = usable(paper_suite(episodes, baselines))
    for n in notes:
        print(f"bench paper: {n}", file=sys.stderr)
    run_dir = run_dir if run_dir is not None else default_run_dir(suite)
    resume = (run_dir / MANIFEST).exists() and not force
    try:
        run_suite(suite, run_dir, workers=workers, resume=resume, force=force,
                  progress=progress, argv=argv)
    except SuiteMismatchError as e:
        raise BenchError(f"{e} (bench paper: add --force to rerun {run_dir})") from e
    res = generate(run_dir, fig_episodes=[fig_episode], quiet=True)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in ("table1.md", "table1.tex", "summary.csv"):
        shutil.copyfile(run_dir / name, out / name)
        written.append(name)
    recorded = load_manifest(run_dir)
    made = recorded.git_dirty_code if recorded is not None else None
    if made and recorded is not None:  # episodes from uncommitted code: say so, loudly
        mark = (f"**Not reproducible from a commit: made with uncommitted changes to "
                f"{', '.join(made[:5])} (on top of {recorded.git_commit}).**")
        for name, prefix in (("table1.md", ""), ("table1.tex", "% ")):
            (out / name).write_text(f"{prefix}{mark}\n\n" + (out / name).read_text())
    fig4 = run_dir / "figures" / f"trajectories_paper_ep{fig_episode}.png"
    if fig4.exists():
        shutil.copyfile(fig4, out / "fig4_trajectories.png")
        written.append("fig4_trajectories.png")
    agents = [ControllerEntry(name=a, spec=a) for a in PAPER_CONTROLLERS[1:]]
    if fig_training(training_logs(agents), out / "fig3_training.png"):
        written.append("fig3_training.png")
    else:
        print("bench paper: no training logs under agents/checkpoints/*/seed*/ - Fig. 3 skipped "
              "(make them with: bench train --agent eddpg --seed 0)", file=sys.stderr)
    return {**res, "written": written, "run_dir": run_dir, "episodes": suite.episodes}
