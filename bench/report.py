"""``bench report DIR``: tables and figures of a run folder, from ``episodes.csv`` alone
(plus ``trajectories/`` for the trajectory panels), so they can be regenerated without
rerunning anything.

Outputs: ``summary.csv`` (per controller x level, with intervals), ``paired.csv`` (paired
success differences per level), ``table1.md`` / ``table1.tex`` (the paper's Table I view
beside the paper's own numbers, then every level) and ``figures/``.
"""

from __future__ import annotations

import argparse
import json
import math
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from bench.errors import BenchError

if TYPE_CHECKING:
    import pandas as pd

TRAIN_AGENTS = ("ddpg", "eddpg")


# ---------------------------------------------------------------------------- reference
def default_reference_path() -> Path:
    """``paper/reference.yaml`` of the source checkout this package runs from."""
    return Path(__file__).resolve().parents[1] / "paper" / "reference.yaml"


def load_reference(path: Path | None = None) -> dict[str, Any] | None:
    """The paper's Table I numbers, or None when the file is absent (a wheel install)."""
    p = path or default_reference_path()
    if not p.exists():
        if path is not None:
            raise BenchError(f"reference file {p} does not exist")
        return None
    try:
        ref = yaml.safe_load(p.read_text())
    except (OSError, yaml.YAMLError) as e:
        raise BenchError(f"cannot read reference {p}: {' '.join(str(e).split())}") from e
    if not isinstance(ref, dict) or not isinstance(ref.get("controllers"), dict):
        raise BenchError(f"reference {p}: needs a 'controllers' mapping")
    return ref


# ---------------------------------------------------------------------------- formatting
def _pct(x: float) -> str:
    return "–" if not math.isfinite(x) else f"{100 * x:.0f} %"


def _rate_ci(r: Any) -> str:
    return f"{100 * r.success_rate:.0f} % [{100 * r.success_lo:.0f}, {100 * r.success_hi:.0f}]"


def _steps_ci(r: Any) -> str:
    if not math.isfinite(r.steps_mean):
        return "–"
    return f"{r.steps_mean:.0f} [{r.steps_lo:.0f}, {r.steps_hi:.0f}]"


def _num(x: float, fmt: str = ".2f") -> str:
    return "–" if not math.isfinite(x) else format(x, fmt)


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _tex_escape(s: str) -> str:
    for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_"),
                 ("#", r"\#"), ("$", r"\$"), ("~", r"\textasciitilde{}"), (">", r"$>$"),
                 ("[", "{[}"), ("]", "{]}"), ("–", "--")):
        s = s.replace(a, b)
    return s


def _tex_table(header: list[str], rows: list[list[str]], caption: str, label: str) -> str:
    cols = "l" + "r" * (len(header) - 1)
    out = [r"\begin{table}[t]", r"\centering", r"\small", f"\\caption{{{_tex_escape(caption)}}}",
           f"\\label{{{label}}}", f"\\begin{{tabular}}{{{cols}}}", r"\toprule",
           " & ".join(_tex_escape(h) for h in header) + r" \\", r"\midrule"]
    out += [" & ".join(_tex_escape(c) for c in r) + r" \\" for r in rows]
    out += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(out)


# ---------------------------------------------------------------------------- tables
def table1_rows(summary: pd.DataFrame, level: str, ref: dict[str, Any] | None
                ) -> tuple[list[str], list[list[str]]]:
    """The paper's Table I view at ``level``: ours beside the paper's, per controller."""
    header = ["Controller", "Success (ours) [95 % CI]", "Success (paper)",
              "Steps to target (ours) [95 % CI]", "Steps (paper)", "Collision", "Trapped",
              "Timeout", "Path ratio", "n"]
    rows = []
    refc = (ref or {}).get("controllers", {})
    for r in summary[summary["level"] == level].itertuples():
        p = refc.get(r.controller, {})
        rows.append([
            str(r.controller), _rate_ci(r),
            _pct(float(p["success_rate"])) if "success_rate" in p else "–",
            _steps_ci(r), str(p.get("steps", "–")).replace("|", "/"),
            _pct(r.collision_rate), _pct(r.trapped_rate), _pct(r.timeout_rate),
            _num(r.path_ratio_mean), str(r.episodes),
        ])
    return header, rows


def levels_rows(summary: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    header = ["Controller", "Level", "Attack", "Intensity", "n", "Success [95 % CI]",
              "Steps [95 % CI]", "Collision", "Trapped", "Timeout", "Out of bounds", "Error",
              "Path ratio", "Extra path vs clean (m)", "Max deviation (m)"]
    rows = [[str(r.controller), str(r.level), str(r.attack), f"{r.intensity:g}",
             str(r.episodes), _rate_ci(r), _steps_ci(r), _pct(r.collision_rate),
             _pct(r.trapped_rate), _pct(r.timeout_rate), _pct(r.out_of_bounds_rate),
             _pct(r.error_rate), _num(r.path_ratio_mean), _num(r.extra_path_mean, ".1f"),
             _num(r.deviation_mean, ".1f")]
            for r in summary.itertuples()]
    return header, rows


def paper_level(manifest: dict[str, Any], ref: dict[str, Any] | None,
                levels: list[str]) -> str | None:
    """The level to show as Table I: the reference's (``paper``), else the first attack."""
    want = (ref or {}).get("level", "paper")
    if want in levels:
        return want
    suite_levels = manifest.get("suite", {}).get("levels", [])
    attacked = [lv["label"] for lv in suite_levels if lv.get("attack") != "none"
                and lv["label"] in levels]
    return attacked[0] if attacked else (levels[0] if levels else None)


def write_tables(out: Path, df: pd.DataFrame, manifest: dict[str, Any],
                 ref: dict[str, Any] | None) -> tuple[pd.DataFrame, str]:
    """summary.csv, paired.csv, table1.md, table1.tex; returns the summary and Table I."""
    import pandas as pd

    from bench.metrics import paired_differences, summarize

    suite = manifest.get("suite", {})
    controllers = [c["name"] for c in suite.get("controllers", [])] or None
    levels = [lv["label"] for lv in suite.get("levels", [])] or None
    if controllers:
        controllers = [c for c in controllers if (df["controller"] == c).any()]
    if levels:
        levels = [lv for lv in levels if (df["level"] == lv).any()]
    summary = summarize(df, controllers, levels)
    summary.to_csv(out / "summary.csv", index=False)
    ctrl_list = controllers or list(dict.fromkeys(df["controller"]))
    level_list = levels or list(dict.fromkeys(df["level"]))
    paired = [paired_differences(df, lv, ctrl_list) for lv in level_list]
    pd.concat(paired, ignore_index=True).to_csv(out / "paired.csv", index=False)

    lvl = paper_level(manifest, ref, level_list)
    h1, r1 = table1_rows(summary, lvl, ref) if lvl else ([], [])
    h2, r2 = levels_rows(summary)
    level_desc: dict[str, Any] = next(
        (lv for lv in suite.get("levels", []) if lv["label"] == lvl), {})
    attack = (f"`{level_desc.get('attack')}` {json.dumps(level_desc.get('params', {}))}"
              if level_desc else "")
    shash = str(manifest.get("suite_hash", ""))[:12]
    prov = (f"suite `{suite.get('name', '?')}` (hash `{shash}`), "
            f"commit `{str(manifest.get('git_commit') or '?')[:10]}`"
            f"{' (dirty)' if manifest.get('git_dirty') else ''}, "
            f"{manifest.get('episodes', len(df))} episodes, seed {suite.get('seed', '?')}, "
            f"backend {manifest.get('backend', '?')}")
    cmd = " ".join(manifest.get("argv", [])) or "?"
    t1 = _md_table(h1, r1) if r1 else "(no episodes at this level)"
    notes = ("Success: Wilson 95 % interval. Steps to target: mean over successful episodes, "
             "percentile-bootstrap 95 % interval (2000 resamples, seeded). Path ratio: driven "
             "path over the shortest grid path around the real obstacles, successes only. "
             "Paired design: every controller and level ran the same layouts (same seeds).")
    md = [f"# Table I: level `{lvl}` ({attack})", "", t1, "",
          f"Paper column: {(ref or {}).get('source', 'no reference file found')}.", "",
          "## All levels", "", _md_table(h2, r2), "", notes, "",
          f"Made by `{cmd}`; {prov}.", ""]
    (out / "table1.md").write_text("\n".join(md))
    tex = []
    if r1:
        tex.append(_tex_table(h1, r1, f"Success and steps to target under level {lvl}, "
                              "ours beside the paper's Table I", "tab:table1"))
    tex.append(_tex_table(h2, r2, "All controllers and attack levels", "tab:levels"))
    (out / "table1.tex").write_text(
        "% needs \\usepackage{booktabs}\n% " + notes + "\n% " + prov + "\n"
        + "\n\n".join(tex) + "\n")
    return summary, t1


# ---------------------------------------------------------------------------- figures
def fig_success_vs_intensity(summary: pd.DataFrame, manifest: dict[str, Any], path: Path
                             ) -> None:
    """Success rate vs attack intensity per controller, Wilson intervals; one panel per
    attack kind, the clean level drawn at intensity 0 in each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = [k for k in dict.fromkeys(summary["attack"]) if k != "none"] or ["none"]
    fig, axes = plt.subplots(1, len(kinds), figsize=(4.2 * len(kinds), 3.4), sharey=True,
                             squeeze=False)
    controllers = list(dict.fromkeys(summary["controller"]))
    for ax, kind in zip(axes[0], kinds, strict=True):
        for i, c in enumerate(controllers):
            g = summary[(summary["controller"] == c) &
                        ((summary["attack"] == kind) | (summary["attack"] == "none"))]
            g = g.sort_values("intensity", kind="stable")
            if g.empty:
                continue
            y = g["success_rate"].to_numpy()
            err = np.stack([y - g["success_lo"].to_numpy(), g["success_hi"].to_numpy() - y])
            off = (i - (len(controllers) - 1) / 2) * 0.04  # keep error bars apart
            ax.errorbar(g["intensity"].to_numpy() + off, y, yerr=err, marker="o", ms=4,
                        capsize=3, label=c, color=f"C{i}")
        ax.set_title(f"attack: {kind}")
        ax.set_xlabel("intensity (phantoms)")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success rate (Wilson 95 % CI)")
    axes[0][-1].legend(fontsize=8, loc="best")
    fig.suptitle(f"{manifest.get('suite', {}).get('name', '')}: success vs attack intensity",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _task_lookup(out: Path) -> dict[tuple[str, str, int], str]:
    """(controller, level, episode) -> the task file holding its trajectory."""
    idx = {}
    for p in sorted((out / "shards").glob("*.json")):
        shard = json.loads(p.read_text())
        for r in shard["rows"]:
            idx[(r["controller"], r["level"], int(r["episode"]))] = shard["task"]
    return idx


def fig_trajectories(out: Path, df: pd.DataFrame, level: str, episode: int,
                     controllers: list[str], path: Path, r_target: float = 1.5,
                     stages: int = 3) -> bool:
    """Fig. 4-like panels: one column per controller, rows as the episode progresses;
    real obstacles, phantoms (as perceived at that step) and the path so far."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bench.render import draw_scene
    from bench.runner import load_trajectories

    lookup = _task_lookup(out)
    cols = []
    for c in controllers:
        tid = lookup.get((c, level, episode))
        if tid is None or not (out / "trajectories" / f"{tid}.npz").exists():
            continue
        a = load_trajectories(out, tid).get(episode)
        if a and "poses" in a:
            row = df[(df["controller"] == c) & (df["level"] == level) & (df["episode"] == episode)]
            cols.append((c, a, row.iloc[0] if len(row) else None))
    if not cols:
        return False
    first = cols[0][1]
    pts = np.concatenate([a["poses"][:, :2] for _, a, _ in cols]
                         + [first["start"][None], first["target"][None]])
    lo, hi = pts.min(axis=0) - 6, pts.max(axis=0) + 6
    span = float(max(hi - lo))
    mid = (lo + hi) / 2
    fig, axes = plt.subplots(stages, len(cols), figsize=(3.0 * len(cols), 3.0 * stages),
                             squeeze=False)
    for j, (c, a, row) in enumerate(cols):
        poses = a["poses"]
        counts = a["phantom_counts"]
        offs = np.concatenate([[0], np.cumsum(counts)])
        ocounts = a["obstacle_counts"]
        ooffs = np.concatenate([[0], np.cumsum(ocounts)])
        T = len(poses) - 1
        for i in range(stages):
            t = max(1, round(T * (i + 1) / stages)) if T > 0 else 0
            k = min(t, len(counts) - 1)
            ph = a["phantoms"][offs[k]:offs[k + 1]]
            ko = min(t, len(ocounts) - 1)
            obs = a["obstacles"][ooffs[ko]:ooffs[ko + 1]]
            ax = axes[i][j]
            draw_scene(ax, obs, ph, poses[: t + 1, :2], a["start"], a["target"], r_target,
                       (poses[t, 0], poses[t, 1], poses[t, 2]), color=f"C{j}")
            ax.set_xlim(mid[0] - span / 2, mid[0] + span / 2)
            ax.set_ylim(mid[1] - span / 2, mid[1] + span / 2)
            ax.tick_params(labelsize=6)
            ax.text(0.02, 0.98, f"t={t}", transform=ax.transAxes, va="top", fontsize=7)
            if i == 0:
                title = c if row is None else f"{c}\n{row['outcome']}, {int(row['steps'])} steps"
                ax.set_title(title, fontsize=8)
    fig.suptitle(f"level {level}, episode {episode}: real obstacles (grey), "
                 "phantoms (red, hatched)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return True


def training_logs(agents: tuple[str, ...] = TRAIN_AGENTS, root: Path | None = None
                  ) -> dict[str, list[Path]]:
    """agent -> its seed folders that hold ``train_episodes.csv``."""
    base = root or Path(str(resources.files("agents"))) / "checkpoints"
    found = {}
    for a in agents:
        seeds = sorted(p for p in (base / a).glob("seed*") if (p / "train_episodes.csv").exists())
        if seeds:
            found[a] = seeds
    return found


def _band(curves: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = min(len(c) for c in curves)
    m = np.stack([c[:n] for c in curves])
    return m.mean(axis=0), m.min(axis=0), m.max(axis=0)


def fig_training(logs: dict[str, list[Path]], path: Path, window: int = 100) -> bool:
    """Fig. 3-like: episode return over training (rolling mean), mean across seeds with a
    min-max band; and the periodic evaluation's success rate under attack."""
    if not logs:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.6))
    for i, (agent, seeds) in enumerate(logs.items()):
        curves, xs = [], None
        for s in seeds:
            e = pd.read_csv(s / "train_episodes.csv")
            r = e["return"].rolling(window, min_periods=1).mean().to_numpy()
            curves.append(r)
            xs = e["episode"].to_numpy() if xs is None or len(e) < len(xs) else xs
        mean, lo, hi = _band(curves)
        x = np.asarray(xs)[: len(mean)]
        ax1.plot(x, mean, color=f"C{i}", label=f"{agent} ({len(seeds)} seeds)")
        ax1.fill_between(x, lo, hi, color=f"C{i}", alpha=0.25)
        evals = [pd.read_csv(s / "train_log.csv") for s in seeds
                 if (s / "train_log.csv").exists()]
        for col, style in (("eval_success_attack", "-"), ("eval_success_clean", ":")):
            cs = [ev[col].to_numpy(dtype=float) for ev in evals if col in ev and len(ev)]
            if cs:
                m, lo2, hi2 = _band(cs)
                steps = evals[0]["step"].to_numpy()[: len(m)]
                ax2.plot(steps, m, style, color=f"C{i}",
                         label=f"{agent}, {col.removeprefix('eval_success_')}")
                ax2.fill_between(steps, lo2, hi2, color=f"C{i}", alpha=0.15)
    ax1.set_xlabel("training episode")
    ax1.set_ylabel(f"return (rolling mean of {window})")
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3)
    ax2.set_xlabel("environment step")
    ax2.set_ylabel("eval success rate")
    ax2.set_ylim(-0.03, 1.03)
    ax2.grid(alpha=0.3)
    if ax2.lines:
        ax2.legend(fontsize=7)
    fig.suptitle("Training curves: mean across seeds, band = min-max", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return True


# ---------------------------------------------------------------------------- entry
def generate(out: Path, *, df: pd.DataFrame | None = None,
             manifest: dict[str, Any] | None = None, reference: Path | None = None,
             fig_episodes: list[int] | None = None, quiet: bool = False,
             training_root: Path | None = None) -> dict[str, Any]:
    """Every table and figure of a run folder; returns what was written."""
    import pandas as pd

    out = Path(out)
    if df is None:
        csv = out / "episodes.csv"
        if not csv.exists():
            raise BenchError(f"{out} has no episodes.csv (is it a finished 'bench run' folder?)")
        df = pd.read_csv(csv, keep_default_na=False, na_values=[""])
        df["error"] = df["error"].fillna("").astype(str)
    if manifest is None:
        mp = out / "manifest.json"
        manifest = json.loads(mp.read_text()) if mp.exists() else {}
    ref = load_reference(reference)
    summary, t1 = write_tables(out, df, manifest, ref)
    figs = out / "figures"
    figs.mkdir(exist_ok=True)
    written = ["summary.csv", "paired.csv", "table1.md", "table1.tex"]
    fig_success_vs_intensity(summary, manifest, figs / "success_vs_intensity.png")
    written.append("figures/success_vs_intensity.png")
    levels = list(dict.fromkeys(summary["level"]))
    lvl = paper_level(manifest, ref, levels)
    controllers = list(dict.fromkeys(summary["controller"]))
    r_target = float(manifest.get("suite", {}).get("env", {}).get("r_target", 1.5))
    if lvl is not None and (out / "shards").is_dir():
        eps = fig_episodes if fig_episodes is not None else sorted(set(df["episode"]))[:1]
        for e in eps:
            p = figs / f"trajectories_{lvl}_ep{e}.png"
            if fig_trajectories(out, df, lvl, int(e), controllers, p, r_target):
                written.append(f"figures/{p.name}")
    specs = {c.get("spec", c.get("name")) for c in manifest.get("suite", {}).get("controllers", [])}
    agents = tuple(a for a in TRAIN_AGENTS if a in specs)
    logs = training_logs(agents, training_root) if agents else {}
    if fig_training(logs, figs / "training_curves.png"):
        written.append("figures/training_curves.png")
    if not quiet:
        print(f"Table I view (level {lvl}):\n{t1}")
    return {"written": written, "summary": summary, "table1": t1, "level": lvl}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", type=Path, help="a 'bench run' output folder")
    p.add_argument("--reference", type=Path, default=None,
                   help="the paper's numbers (default: paper/reference.yaml of this checkout)")
    p.add_argument("--fig-episodes", default=None,
                   help="comma-separated episode indices for trajectory panels (default: 0)")


def main(args: argparse.Namespace) -> int:
    if not args.dir.is_dir():
        raise BenchError(f"{args.dir} is not a folder")
    eps = None
    if args.fig_episodes:
        try:
            eps = [int(x) for x in args.fig_episodes.split(",") if x.strip()]
        except ValueError as e:
            raise BenchError(f"--fig-episodes: expected integers, got {args.fig_episodes!r}") from e
    res = generate(args.dir, reference=args.reference, fig_episodes=eps)
    print(f"bench report: wrote {', '.join(res['written'])} in {args.dir}/")
    return 0
