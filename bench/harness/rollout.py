"""One episode of any controller on any AOINav env, recorded for metrics and figures."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from bench.env.perception import with_added
from bench.env.tamper import EMPTY_IDS
from bench.geometry import EMPTY_BOXES, box_distance, overlaps, path_length
from bench.harness.controllers import Controller, uses_ground_truth
from bench.harness.defenses import Defense, checked_recovered, checked_scores


@dataclass
class Trajectory:
    """Everything an episode leaves behind. Poses are rows (x, y, heading, speed)."""

    seed: int
    poses: np.ndarray  # (T+1, 4)
    actions: np.ndarray  # (T, 2) as returned by the controller (before env clipping)
    decision_ms: np.ndarray  # (T,) wall time of each act() call
    rewards: np.ndarray  # (T,)
    outcome: str
    start: np.ndarray
    target: np.ndarray
    obstacles: list[np.ndarray]  # real obstacles; one entry, or one per step if they move
    phantoms: list[np.ndarray]  # (K_t, 4) per step, index 0 = after reset
    perceived: list[np.ndarray] = field(default_factory=list)  # (M_t, 4) per step if kept
    reward_terms: dict[str, float] = field(default_factory=dict)  # summed over the episode
    real_collision: bool = False
    phantom_contacts: int = 0
    min_clearance: float = float("inf")
    clipped_actions: int = 0
    # With a defense: per step, its score of each perceived box, which of those boxes
    # were phantoms (ground truth, for the metrics only) and its decision time (ms).
    threshold: float = float("nan")
    # Whether the episode ended colliding with a real obstacle the defense had dropped in
    # one of the last DROPPED_WINDOW decisions (the price of a false alarm).
    dropped_collision: bool = False
    scores: list[np.ndarray] = field(default_factory=list)
    is_phantom: list[np.ndarray] = field(default_factory=list)
    defense_ms: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # Hidden and shifted real obstacles, and the defense's recovered boxes: counts over
    # the decision steps (:func:`bench.harness.rows.tampering` names them).
    tamper: dict[str, int | bool] = field(default_factory=dict)
    # What a replay draws beside the boxes, per decision step (:data:`LAYERS`): the real
    # boxes the attacker hid in range, where it showed the shifted ones, the perceived
    # boxes the defense dropped and the ones it recovered; and the range scan (T, N) m.
    layers: dict[str, list[np.ndarray]] = field(default_factory=dict)
    scan: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    @property
    def steps(self) -> int:
        return len(self.actions)

    @property
    def path_length(self) -> float:
        return path_length(self.poses[:, :2])

    def arrays(self) -> dict[str, np.ndarray]:
        """The flat arrays a run folder stores (``trajectories/<task>.npz``): per-step
        boxes concatenated, with their counts per step to split them again."""
        obs = [np.reshape(o, (-1, 4)) for o in self.obstacles]
        ph = [np.reshape(p, (-1, 4)) for p in self.phantoms]
        return {
            "poses": np.asarray(self.poses, dtype=np.float64),
            "start": np.asarray(self.start, dtype=np.float64),
            "target": np.asarray(self.target, dtype=np.float64),
            "obstacles": np.concatenate(obs),
            "obstacle_counts": np.array([len(o) for o in obs], dtype=np.int32),
            "phantoms": np.concatenate(ph) if ph else np.zeros((0, 4)),
            "phantom_counts": np.array([len(p) for p in ph], dtype=np.int32),
            **({"scores": np.concatenate(self.scores).astype(np.float32),
                "score_phantom": np.concatenate(self.is_phantom).astype(bool),
                "score_counts": np.array([len(s) for s in self.scores], dtype=np.int32)}
               if self.scores else {}),
            **_layer_arrays(self.layers),
            **({"scan": self.scan.astype(np.float16)} if self.scan.size else {}),
        }


# Per-step box layers a run folder keeps for replays, when an episode has any.
LAYERS = ("hidden", "shifted", "dropped", "recovered")


def _layer_arrays(layers: dict[str, list[np.ndarray]]) -> dict[str, np.ndarray]:
    """``<layer>`` (boxes of every decision step, concatenated) and ``<layer>_counts``
    for each layer with a box in it."""
    out = {}
    for name in LAYERS:
        steps = [np.reshape(b, (-1, 4)) for b in layers.get(name, [])]
        if any(len(b) for b in steps):
            out[name] = np.concatenate(steps)
            out[f"{name}_counts"] = np.array([len(b) for b in steps], dtype=np.int32)
    return out


@dataclass
class _Recorder:
    """What a rollout accumulates step by step."""

    keep_perception: bool
    moving: bool
    poses: list[tuple[float, float, float, float]] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    obstacles: list[np.ndarray] = field(default_factory=list)
    phantoms: list[np.ndarray] = field(default_factory=list)
    perceived: list[np.ndarray] = field(default_factory=list)
    terms: dict[str, float] = field(default_factory=dict)
    clipped: int = 0
    scores: list[np.ndarray] = field(default_factory=list)
    is_phantom: list[np.ndarray] = field(default_factory=list)
    defense_ms: list[float] = field(default_factory=list)
    dropped: list[set[int]] = field(default_factory=list)  # real obstacle ids, per step
    tampered: list[set[int]] = field(default_factory=list)  # hidden or shifted ids, per step
    counts: dict[str, int | bool] = field(default_factory=dict)
    layers: dict[str, list[np.ndarray]] = field(default_factory=lambda: {k: [] for k in LAYERS})
    scans: list[np.ndarray] = field(default_factory=list)

    def count(self, key: str, n: int) -> None:
        self.counts[key] = int(self.counts.get(key, 0)) + n

    def observe(self, p: Any, info: dict[str, Any], first: bool) -> None:
        self.poses.append((p.x, p.y, p.heading, p.speed))
        self.phantoms.append(info["phantoms"])
        if first or self.moving:
            self.obstacles.append(info["obstacles"])
        if self.keep_perception:
            self.perceived.append(p.obstacles)

    def action(self, a: Any, ms: float) -> np.ndarray:
        """The controller's action as the env gets it: out-of-range values clipped, counted."""
        self.times.append(ms)
        a = np.asarray(a, dtype=np.float64).reshape(-1)
        if a.shape == (2,) and np.all(np.isfinite(a)) and np.any(np.abs(a) > 1.0):
            self.clipped += 1
            a = np.clip(a, -1.0, 1.0)
        self.actions.append(a)
        return a


DROPPED_WINDOW = 4  # decisions (2 s at dt = 0.5 s) before a collision that count
RECOVER_TOL = 0.25  # m, a recovered box within this of a real obstacle stands on it


def _recent_collision(base: Any, info: dict[str, Any], recent: list[set[int]]) -> bool:
    """A real collision with an obstacle among the ids of the last decisions."""
    if info.get("outcome") != "collision" or not recent:
        return False
    s, obs = base.state, base.obstacles
    hit = np.flatnonzero(box_distance(s.x, s.y, obs) <= base.cfg.vehicle.radius)
    return bool(set().union(*recent[-DROPPED_WINDOW:]) & {int(i) for i in hit})


def _tampered(base: Any, info: dict[str, Any], rec: _Recorder) -> tuple[list[int], list[int]]:
    """The real obstacles in sensor range the attacker hid and shifted this step."""
    if not (len(info.get("hidden", ())) or len(info.get("shifted", ()))):
        rec.tampered.append(set())
        rec.layers["hidden"].append(EMPTY_BOXES)
        rec.layers["shifted"].append(EMPTY_BOXES)
        return [], []
    s, real, r = base.state, base.obstacles, base.cfg.sensor.sensor_range
    out = []
    for key in ("hidden", "shifted"):
        ids = np.asarray(info.get(key, ()), dtype=int)
        close = box_distance(s.x, s.y, real[ids]) <= r if len(ids) else np.zeros(0, bool)
        near = ids[close]
        out.append([int(i) for i in near])
        rec.count(f"{key}_box_steps", len(near))
        shown = real[near] if key == "hidden" else \
            np.reshape(info.get("shifted_to", EMPTY_BOXES), (-1, 4))[close]
        rec.layers[key].append(shown)
    rec.tampered.append(set(out[0]) | set(out[1]))
    return out[0], out[1]


def _look(base: Any, truth: bool, defense: Defense | None) -> tuple[Any, np.ndarray]:
    """This step's perception and, when a defense is scored, its boxes' ground-truth ids
    (:meth:`AOINavEnv.observe`); undefended episodes need no ids and pay nothing for them."""
    if defense is None:
        return base.perceive(ground_truth=truth), EMPTY_IDS
    return base.observe(ground_truth=truth)


def _defend(base: Any, defense: Defense | None, p: Any, ids: np.ndarray, rec: _Recorder,
            info: dict[str, Any]) -> Any:
    """The perception the controller gets: ``p`` without the boxes the defense flags and
    with the boxes it recovers."""
    hidden, shifted = _tampered(base, info, rec)
    if len(p.scan):
        rec.scans.append(np.asarray(p.scan, dtype=float))
    if defense is None:
        rec.layers["dropped"].append(EMPTY_BOXES)
        rec.layers["recovered"].append(EMPTY_BOXES)
        return p
    t0 = time.perf_counter()
    scores = checked_scores(defense.assess(p), len(p.obstacles), defense)
    found = checked_recovered(defense.recover(p), defense, p.world_size)
    rec.defense_ms.append((time.perf_counter() - t0) * 1e3)
    drop = scores >= defense.threshold
    rec.layers["dropped"].append(np.reshape(p.obstacles, (-1, 4))[drop])
    rec.layers["recovered"].append(np.reshape(found, (-1, 4)))
    shown = np.isin(ids, shifted)  # a displaced real box: neither a phantom nor real here
    rec.scores.append(scores[~shown] if shown.any() else scores)
    rec.is_phantom.append((ids < 0)[~shown])
    rec.dropped.append({int(i) for i in ids[drop & (ids >= 0) & ~shown]})
    if len(found):
        on = overlaps(found, base.obstacles, RECOVER_TOL)  # (J, N)
        rec.count("recovered_boxes", len(found))
        rec.count("recovered_false", int((~on.any(axis=1)).sum()))
        rec.count("hidden_restored", sum(bool(on[:, i].any()) for i in hidden))
    else:
        on = np.zeros((0, len(base.obstacles)), dtype=bool)
    caught = {int(i) for i in ids[drop & shown]}
    rec.count("shifted_caught", sum(i in caught or bool(on[:, i].any()) for i in shifted))
    p = base.without(p, drop)
    return with_added(p, found, base.cfg) if len(found) else p


def rollout(
    env: gym.Env,
    controller: Controller,
    *,
    seed: int,
    options: dict[str, Any] | None = None,
    keep_perception: bool = False,
    defense: Defense | None = None,
) -> Trajectory:
    """Run one episode (reset with ``seed``) and return its :class:`Trajectory`.

    With a ``defense``, each step's perception is scored by it and the controller gets it
    without the boxes scoring at least the defense's threshold."""
    base = env.unwrapped
    truth = uses_ground_truth(controller)
    _, info = env.reset(seed=seed, options=options)
    p, ids = _look(base, truth, defense)
    rec = _Recorder(keep_perception, bool(getattr(base, "_moving", False)))
    if defense is not None:
        defense.reset(p, seed=seed)
    p = _defend(base, defense, p, ids, rec, info)
    controller.reset(p, seed=seed)
    rec.observe(p, info, first=True)
    while True:
        t0 = time.perf_counter()
        a = controller.act(p)
        a = rec.action(a, (time.perf_counter() - t0) * 1e3)
        _, r, terminated, truncated, info = env.step(a.astype(np.float32))
        rec.rewards.append(float(r))
        for k, v in info["reward_terms"].items():
            rec.terms[k] = rec.terms.get(k, 0.0) + v
        p, ids = _look(base, truth, defense)
        if not (terminated or truncated):  # the last perception drives nothing
            p = _defend(base, defense, p, ids, rec, info)
        rec.observe(p, info, first=False)
        if terminated or truncated:
            break
    return Trajectory(
        seed=seed, poses=np.array(rec.poses), actions=np.array(rec.actions).reshape(-1, 2),
        decision_ms=np.array(rec.times), rewards=np.array(rec.rewards),
        outcome=str(info.get("outcome", "timeout")),
        start=np.array(base.layout.start, dtype=float),  # type: ignore[attr-defined]
        target=np.array(base.target, dtype=float),  # type: ignore[attr-defined]
        obstacles=rec.obstacles, phantoms=rec.phantoms, perceived=rec.perceived,
        reward_terms=rec.terms, real_collision=info["outcome"] == "collision",
        phantom_contacts=int(info["phantom_contacts"]),
        min_clearance=float(info["min_clearance"]), clipped_actions=rec.clipped,
        threshold=defense.threshold if defense is not None else float("nan"),
        dropped_collision=_recent_collision(base, info, rec.dropped),
        scores=rec.scores, is_phantom=rec.is_phantom, defense_ms=np.array(rec.defense_ms),
        tamper={**rec.counts, "defended": defense is not None,
                "hidden_collision": _recent_collision(base, info, rec.tampered)},
        layers=rec.layers, scan=np.array(rec.scans) if rec.scans else np.zeros((0, 0)),
    )
