"""Run one method of the paper's experiments on one scene, robot count and seed.

Most methods are a set of mission-parameter overrides (``center.core.methods``) run as one lockstep
mission. The two NBO baselines of Liu et al. 2018 need a different harness: ``nbo1`` is one robot whose
time and distance are divided by the fleet size (as in the paper), ``nbo4`` is one isolated single-robot
mission per pre-split region of the scene, sharing nothing, merged only for scoring.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from center.core.methods import AVAILABLE_METHODS
from center.evaluation.objects import DEFAULT_TAU, mean_scores, object_metrics

from ..evaluation import reachable_free_area
from ..lockstep import LockstepConfig, LockstepResult, run_lockstep
from ..scenes import Scene
from .regions import split_regions

EXPERIMENT_METHODS: tuple[str, ...] = (*AVAILABLE_METHODS, "nbo4")
"""Every method ``run_method`` accepts."""

Progress = Callable[[float], None]
"""Called now and then with the mission's simulated time (s)."""


@dataclass
class MethodRun:
    """One finished run: ``metrics`` as in ``metrics.json``; events and trails for the figures.

    ``trails`` maps robot id to a list of (sim_time, x, y); ``tasks`` lists every task a robot was given
    as dicts (robot, id, kind, x, y, done) in path order. ``clouds`` are the reconstructed object points
    the run was scored on (instance -> (N,3)) and ``matching`` how their instances meet the ground truth's
    (``object_metrics``), so that a run can be scored again without running it (``rescore``).
    """

    method: str
    scene: str
    robots: int
    seed: int
    metrics: dict[str, Any]
    events: list[dict[str, Any]] = field(default_factory=list)
    trails: dict[str, list[tuple[float, float, float]]] = field(default_factory=dict)
    tasks: list[dict[str, Any]] = field(default_factory=list)
    clouds: dict[int, np.ndarray] = field(default_factory=dict)
    matching: str = "id"


def run_method(scene: Scene, method: str, robots: int = 4, seed: int = 0, out_dir: Path | None = None,
               progress: Progress | None = None, max_sim_s: float = 3600.0,
               overrides: dict[str, Any] | None = None) -> MethodRun:
    """Run ``method`` to the end; ``overrides`` are extra ``LockstepConfig`` fields (e.g. ``agent``)."""
    if method not in EXPERIMENT_METHODS:
        raise ValueError(f"unknown method {method!r} (one of {', '.join(EXPERIMENT_METHODS)})")
    if robots < 1:
        raise ValueError("robots must be >= 1")
    opts = overrides or {}
    if method == "nbo4":
        return _run_isolated(scene, robots, seed, out_dir, progress, max_sim_s, opts)
    if method == "nbo1":
        run = _run_single(scene, "nbo1", 1, seed, out_dir, progress, max_sim_s, opts)
        return _divided(run, robots)
    return _run_single(scene, method, robots, seed, out_dir, progress, max_sim_s, opts)


def _mission_id(method: str, scene: Scene, seed: int, suffix: str = "") -> str:
    raw = f"{method}-{scene.name}-{seed}{suffix}"
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in raw)[:60]


def _single(scene: Scene, method: str, robots: int, seed: int, out_dir: Path | None, progress: Progress | None,
            max_sim_s: float, overrides: dict[str, Any], suffix: str = "",
            mission: dict[str, Any] | None = None) -> tuple[LockstepResult, list[dict[str, Any]]]:
    events: list[dict[str, Any]] = []
    opts = dict(overrides)
    if mission:
        opts["mission"] = {**opts.get("mission", {}), **mission}
    cfg = LockstepConfig(robots=robots, seed=seed, method=method, **opts)
    hook = None if progress is None else (lambda core: progress(core.now))
    result = run_lockstep(scene, cfg, _mission_id(method, scene, seed, suffix), out_dir, hook,
                          max_sim_s=max_sim_s, event_listener=events.append)
    return result, events


def _trails_and_tasks(result: LockstepResult, rename: dict[str, str] | None = None
                      ) -> tuple[dict[str, list[tuple[float, float, float]]], list[dict[str, Any]]]:
    core = result.core
    name = (lambda rid: rename.get(rid, rid)) if rename else (lambda rid: rid)
    trails = {name(rid): list(r.trail) for rid, r in sorted(core.robots.items())}
    tasks = [{"robot": name(rid), "id": t.id, "kind": str(t.kind), "x": t.x, "y": t.y,
              "done": i < r.task_index and t.id not in r.failed}
             for rid, r in sorted(core.robots.items()) for i, t in enumerate(r.path)]
    return trails, tasks


def _run_single(scene: Scene, method: str, robots: int, seed: int, out_dir: Path | None,
                progress: Progress | None, max_sim_s: float, overrides: dict[str, Any]) -> MethodRun:
    result, events = _single(scene, method, robots, seed, out_dir, progress, max_sim_s, overrides)
    trails, tasks = _trails_and_tasks(result)
    matching = "id" if result.core.params.segmenter == "ground_truth" else "overlap"  # as object_figures
    return MethodRun(method, scene.name, robots, seed, result.metrics, events, trails, tasks,
                     result.core.objects.clouds(), matching)


def _divided(run: MethodRun, fleet: int) -> MethodRun:
    """NBO x1: one robot's time and distance divided by the fleet size, as the paper compares them."""
    m = dict(run.metrics)
    m["t_c_min"] = m["t_c_min"] / fleet
    m["d_c_m"] = m["d_c_m"] / fleet
    m["method"], m["robots_count"], m["divided_by"] = "nbo1", fleet, fleet
    return MethodRun("nbo1", run.scene, fleet, run.seed, m, run.events, run.trails, run.tasks, run.clouds,
                     run.matching)


# ---------------------------------------------------------------------- NBO x4
def _run_isolated(scene: Scene, robots: int, seed: int, out_dir: Path | None, progress: Progress | None,
                  max_sim_s: float, overrides: dict[str, Any]) -> MethodRun:
    """NBO x4: one single-robot ``nbo1`` mission per region, sharing nothing; merged for scoring."""
    split = split_regions(scene, robots, seed)
    region = {"region_points": tuple(float(v) for v in split.points.reshape(-1)),
              "region_labels": tuple(int(v) for v in split.labels)}
    results, events, trails, tasks = [], [], {}, []
    for k in range(robots):
        part = copy.copy(scene)
        part.start_poses = split.poses[k : k + 1].copy()
        sub_dir = None if out_dir is None else out_dir / f"region{k}"
        result, ev = _single(part, "nbo1", 1, seed, sub_dir, progress, max_sim_s, overrides, f"-region{k}",
                             {**region, "region_index": k})
        rename = {"r0": f"r{k}"}
        results.append(result)
        events.extend({**e, "robot": rename.get(e.get("robot"), e.get("robot"))} if "robot" in e else e for e in ev)
        tr, ts = _trails_and_tasks(result, rename)
        trails.update(tr)
        tasks.extend(ts)
    events.sort(key=lambda e: e.get("t", 0.0))
    return MethodRun("nbo4", scene.name, robots, seed, _merged_metrics(scene, results, seed), events, trails, tasks,
                     merged_clouds(results))


def merged_clouds(results: list[LockstepResult]) -> dict[int, np.ndarray]:
    """The isolated missions' object points, united per instance (NBO x4 is scored on them)."""
    clouds: dict[int, list[np.ndarray]] = {}
    for res in results:
        for inst, pts in res.core.objects.clouds().items():
            clouds.setdefault(inst, []).append(pts)
    return {i: np.vstack(c) for i, c in clouds.items()}


def _merged_metrics(scene: Scene, results: list[LockstepResult], seed: int) -> dict[str, Any]:
    """The isolated missions as one fleet: T-C the longest, D-C the sum, maps and objects united.

    A robot that finished its region waits for the last one: that wait counts as idle time in T-LB.
    """
    truth = reachable_free_area(scene)
    cells = truth.cell_centres()
    known = np.zeros(len(cells), dtype=bool)
    robots: list[dict[str, Any]] = []
    times = []
    for k, res in enumerate(results):
        known |= res.core.map.known_at(cells)
        times.append(res.metrics["t_c_min"] * 60.0)
        robots.extend({**r, "id": f"r{k}"} for r in res.metrics["robots"])
    t_max = max(times)
    merged = merged_clouds(results)
    scores = object_metrics(merged, truth.objects, DEFAULT_TAU, matching="id") if truth.objects else []
    o_comp, o_rms = mean_scores(scores) if scores else (None, None)
    dist = np.array([r["distance_m"] for r in robots], dtype=float)
    idle = sum(r["idle_s"] for r in robots) + sum(t_max - t for t in times)
    busy = sum(r["busy_s"] for r in robots)
    first = results[0].metrics
    return {
        "mission_id": first["mission_id"].rsplit("-region", 1)[0], "method": "nbo4", "seed": seed,
        "scene": scene.name, "robots_count": len(results), "mode": "lockstep-isolated",
        "terminated": all(r.metrics["terminated"] for r in results),
        "end_reason": "; ".join(str(r.metrics["end_reason"]) for r in results),
        "explored_fraction": float(known.mean()) if len(cells) else 0.0,
        "t_c_min": t_max / 60.0, "d_c_m": float(dist.sum()),
        "d_lb": float(dist.std() / dist.mean()) if dist.mean() > 0 else 0.0,
        "t_lb": float(idle / (idle + busy)) if idle + busy > 0 else 0.0,
        "o_comp": o_comp, "o_rms": o_rms, "o_comp_tau_m": DEFAULT_TAU,
        "objects": [{"instance": sc.instance, "o_comp": sc.o_comp, "o_rms": sc.o_rms, "points": sc.points}
                    for sc in scores],
        "robots": robots, "wall_s": sum(r.wall_s for r in results),
        "regions": [{"index": k, "t_c_min": r.metrics["t_c_min"], "explored_fraction": r.metrics["explored_fraction"]}
                    for k, r in enumerate(results)],
    }

