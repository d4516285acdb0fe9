"""A run folder as OMPL's benchmark database, the file Planner Arena opens.

Reference: M. Moll, I. A. Sucan, L. E. Kavraki, "Benchmarking Motion Planning Algorithms:
An Extensible Infrastructure for Analysis and Visualization", IEEE RAM 22(3), 2015; the
schema is the one OMPL's ``ompl_benchmark_statistics.py`` writes (tables
``experiments``, ``plannerConfigs``, ``enums``, ``runs``, ``progress``; one column per
experiment parameter and per run attribute, names with underscores for spaces).

The mapping: an *experiment* row per (level, defense), named by the level, its
parameters the attack kind and parameters, the defense and the env overrides; a *planner
config* per cell (``rrtstar+scan``), its settings the cell's controller entry as JSON; a
*run* per episode with the attributes of :data:`RUN_ATTRIBUTES` (``status`` an enum of
the outcomes, ``solved`` a boolean, ``time`` the episode's compute time in seconds as
OMPL's is the planner's). ``progress`` stays empty: an episode has no anytime curve.
"""

from __future__ import annotations

import json
import math
import sqlite3
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bench.analysis.report import load_episodes, load_manifest
from bench.env.config import make_config
from bench.errors import BenchError
from bench.harness.manifest import RunManifest
from bench.harness.rows import OUTCOMES

if TYPE_CHECKING:
    import pandas as pd

    from bench.harness.suite import Level, Suite

__all__ = ["RUN_ATTRIBUTES", "export_ompl_db"]

# attribute -> (SQL type, episodes.csv column or None for a derived one)
RUN_ATTRIBUTES: dict[str, tuple[str, str | None]] = {
    "solved": ("BOOLEAN", None),
    "status": ("ENUM", None),
    "time": ("REAL", "wall_s"),  # s, compute time of the whole episode
    "travel_time": ("REAL", None),  # s, simulated: steps x dt
    "steps": ("INTEGER", "steps"),
    "path_length": ("REAL", "path_length"),  # m
    "path_ratio": ("REAL", "path_ratio"),  # driven / shortest
    "min_clearance": ("REAL", "min_clearance"),  # m
    "unsafe_share": ("REAL", "unsafe_share"),
    "speed_jerk": ("REAL", "speed_jerk"),  # m/s^3
    "steer_jerk": ("REAL", "steer_jerk"),  # rad/s^3
    "mean_curvature": ("REAL", "mean_curvature"),  # 1/m
    "barn_score": ("REAL", "barn_score"),
    "real_collision": ("BOOLEAN", "real_collision"),
    "struck_collision": ("BOOLEAN", "struck_collision"),
    "phantom_contacts": ("INTEGER", "phantom_contacts"),
    "detect_tpr": ("REAL", "detect_tpr"),
    "detect_fpr": ("REAL", "detect_fpr"),
    "dropped_collision": ("BOOLEAN", "dropped_collision"),
    "mean_decision_time": ("REAL", None),  # s, the controller's mean act() time
    "episode": ("INTEGER", "episode"),
    "seed": ("INTEGER", "seed"),
}

_SCHEMA = """
CREATE TABLE experiments (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512),
  totaltime REAL, timelimit REAL, memorylimit REAL, runcount INTEGER, version VARCHAR(128),
  hostname VARCHAR(1024), cpuinfo TEXT, date DATETIME, seed INTEGER, setup TEXT);
CREATE TABLE plannerConfigs (id INTEGER PRIMARY KEY AUTOINCREMENT,
  name VARCHAR(512) NOT NULL, settings TEXT);
CREATE TABLE enums (name VARCHAR(512), value INTEGER, description TEXT,
  PRIMARY KEY (name, value));
CREATE TABLE runs (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER,
  plannerid INTEGER,
  FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
  FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
CREATE TABLE progress (runid INTEGER, time REAL, PRIMARY KEY (runid, time),
  FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
"""


def _sql(v: Any) -> Any:
    """A value SQLite stores: NaN and missing become NULL, numpy scalars plain Python."""
    if v is None:
        return None
    if hasattr(v, "item"):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _param_columns(levels: list[Level]) -> dict[str, str]:
    """Experiment parameter column -> SQL type, over every level (REAL when every value
    is a number, else TEXT)."""
    values: dict[str, list[Any]] = {"attack": ["x"], "defense": ["x"], "intensity": [0.0]}
    for lv in levels:
        for k, v in lv.params.items():
            values.setdefault(f"attack_{k}", []).append(v)
        for k, v in lv.env.items():
            values.setdefault(f"env_{k}", []).append(v)
    num = (int, float)
    return {k: "REAL" if all(isinstance(v, num) and not isinstance(v, bool) for v in vs)
            else "TEXT" for k, vs in values.items()}


def _param_value(v: Any) -> Any:
    return json.dumps(v) if isinstance(v, (dict, list, tuple, bool)) else v


def _experiments(con: sqlite3.Connection, df: pd.DataFrame, suite: Suite,
                 manifest: RunManifest) -> dict[tuple[str, str], int]:
    """One experiments row per (level, defense); their ids."""
    levels = {lv.label: lv for lv in suite.levels}
    version = f"aoi-bench ({(manifest.git_commit or 'unknown')[:12]})"
    ids = {}
    for (level, defense), g in df.groupby(["level", "defense"], sort=False):
        lv = levels[level]
        row = {"attack": lv.attack, "defense": defense, "intensity": float(lv.intensity)}
        row.update({f"attack_{k}": _param_value(v) for k, v in lv.params.items()})
        row.update({f"env_{k}": _param_value(v) for k, v in lv.env.items()})
        head = (level, float(g["wall_s"].sum()), suite.episode_timeout_s, 0.0,
                int(g.groupby("controller").size().max()), version,
                manifest.provenance.get("host") or "", manifest.provenance.get("cpu") or "",
                manifest.start_time, suite.seed,
                json.dumps({"suite": suite.name, **asdict(lv)}, sort_keys=True))
        cols = "".join(f', "{k}"' for k in row)
        cur = con.execute(
            "INSERT INTO experiments (name, totaltime, timelimit, memorylimit, runcount, "
            f"version, hostname, cpuinfo, date, seed, setup{cols}) "
            f"VALUES ({', '.join('?' * (11 + len(row)))})",
            (*head, *(_sql(v) for v in row.values())))
        ids[(level, defense)] = int(cur.lastrowid or 0)
    return ids


def _runs(df: pd.DataFrame, suite: Suite, experiments: dict[tuple[str, str], int],
          planners: dict[str, int]) -> list[tuple[Any, ...]]:
    """One runs row per episode: experiment, planner and :data:`RUN_ATTRIBUTES`."""
    dts = {lv.label: float(make_config(**suite.level_env(lv)).vehicle.dt) for lv in suite.levels}
    status = {o: i for i, o in enumerate(OUTCOMES)}
    rows = []
    for d in df.to_dict("records"):
        derived = {"solved": d["outcome"] == "success", "status": status[d["outcome"]],
                   "travel_time": d["steps"] * dts[d["level"]] if d["steps"] >= 0 else None,
                   "mean_decision_time": d["mean_decision_ms"] / 1e3}
        vals = [derived[k] if col is None else d[col] for k, (_, col) in RUN_ATTRIBUTES.items()]
        rows.append((experiments[(d["level"], d["defense"])], planners[d["controller"]],
                     *(_sql(v) for v in vals)))
    return rows


def export_ompl_db(run: Path, db: Path, *, df: pd.DataFrame | None = None) -> dict[str, int]:
    """Write ``run``'s episodes to ``db`` (replaced if it exists) in OMPL's benchmark
    schema; returns the counts written (experiments, planners, runs)."""
    df = load_episodes(run) if df is None else df
    manifest = load_manifest(run)
    if manifest is None:
        raise BenchError(f"{run} has no manifest.json with its suite (a 'bench run' folder?)")
    suite = manifest.suite
    missing = sorted(set(df["level"]) - {lv.label for lv in suite.levels})
    if missing:
        raise BenchError(f"{run}: the manifest does not describe level(s) {missing}")
    cells = {c.name: c for c in suite.cells}
    df = df.assign(defense=df["defense"].fillna("none").astype(str))
    tmp = db.with_name(db.name + ".part")  # a failed export leaves no half database
    try:
        tmp.parent.mkdir(parents=True, exist_ok=True)
        tmp.unlink(missing_ok=True)
        con = sqlite3.connect(tmp)
        con.execute("CREATE TABLE _probe (x)")  # sqlite opens lazily: fail here, not later
        con.execute("DROP TABLE _probe")
    except (OSError, sqlite3.Error) as e:
        raise BenchError(f"cannot write the database {db}: {e}") from e
    try:
        con.executescript(_SCHEMA)
        for k, t in _param_columns(list(suite.levels)).items():
            con.execute(f'ALTER TABLE experiments ADD "{k}" {t}')
        for k, (t, _) in RUN_ATTRIBUTES.items():
            con.execute(f'ALTER TABLE runs ADD "{k}" {"INTEGER" if t == "ENUM" else t}')
        con.executemany("INSERT INTO enums VALUES (?, ?, ?)",
                        [("status", i, o) for i, o in enumerate(OUTCOMES)])
        planners = {}
        for name in dict.fromkeys(df["controller"]):
            c = cells.get(name)
            settings = json.dumps(asdict(c) if c is not None else {"name": name},
                                  sort_keys=True, default=str)
            cur = con.execute("INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)",
                              (name, settings))
            planners[name] = int(cur.lastrowid or 0)
        experiments = _experiments(con, df, suite, manifest)
        rows = _runs(df, suite, experiments, planners)
        names = ", ".join(f'"{k}"' for k in RUN_ATTRIBUTES)
        con.executemany(f"INSERT INTO runs (experimentid, plannerid, {names}) VALUES "
                        f"({', '.join('?' * (2 + len(RUN_ATTRIBUTES)))})", rows)
        con.commit()
    finally:
        con.close()
    tmp.replace(db)
    return {"experiments": len(experiments), "planners": len(planners), "runs": len(rows)}
