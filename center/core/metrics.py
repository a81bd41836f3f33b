"""The mission's figures (paper section 6.2 plus operational ones), as the report contract names them."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..evaluation.objects import DEFAULT_TAU, mean_scores, object_metrics
from .mission import MissionCore, MissionState


def object_figures(core: MissionCore) -> dict[str, Any]:
    """O-Comp / O-RMS per ground-truth object and averaged (None without ground truth)."""
    truth = core.object_truth
    if not truth:
        return {"o_comp": None, "o_rms": None, "objects": [], "o_comp_tau_m": DEFAULT_TAU}
    matching = "id" if core.params.segmenter == "ground_truth" else "overlap"
    scores = object_metrics(core.objects.clouds(), truth, DEFAULT_TAU, matching=matching)
    o_comp, o_rms = mean_scores(scores)
    categories = core.object_categories
    return {
        "o_comp": o_comp, "o_rms": o_rms, "o_comp_tau_m": DEFAULT_TAU,
        "objects": [{"instance": sc.instance, "category": categories.get(sc.instance, "unknown"),
                     "o_comp": sc.o_comp, "o_rms": sc.o_rms, "points": sc.points} for sc in scores],
    }


def mission_metrics(core: MissionCore, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """Every key of ``metrics.json`` (DESIGN.md, "The command-line and report contract")."""
    robots = sorted(core.robots.values(), key=lambda r: r.id)
    dist = np.array([r.distance_m for r in robots], dtype=float)
    busy = np.array([r.busy_s for r in robots], dtype=float)
    idle = np.array([r.idle_s for r in robots], dtype=float)
    d_lb = float(dist.std() / dist.mean()) if dist.size and dist.mean() > 0 else 0.0
    total_time = float(busy.sum() + idle.sum())
    t_c = core.mission_time_s()
    minutes = max(t_c / 60.0, 1e-9)
    c = core.counters
    metrics: dict[str, Any] = {
        "mission_id": core.params.mission_id,
        "state": str(core.state),
        "terminated": core.state is MissionState.FINISHED,
        "end_reason": core.end_reason,
        "explored_fraction": core.explored_fraction(),
        "known_free_area_m2": round(core.map.known_free_area_m2(), 3),
        "t_c_min": t_c / 60.0,
        "d_c_m": float(dist.sum()),
        "d_lb": d_lb,
        "t_lb": float(idle.sum() / total_time) if total_time > 0 else 0.0,
        **object_figures(core),
        "reconstruction": {"frames": core.objects.frames, "assessments": core.objects.assessments,
                           "objects_tracked": len(core.objects.states),
                           "objects_complete": sum(1 for s in core.objects.states.values() if s.complete)},
        "robots": [
            {"id": r.id, "distance_m": r.distance_m, "busy_s": r.busy_s, "idle_s": r.idle_s,
             "tasks_done": r.tasks_done, "tasks_failed": sum(1 for t in r.path[: r.task_index] if t.id in r.failed),
             "mode_switches": r.mode_switches, "lost": r.lost, "scan_seq": r.scans.highest,
             "scans_missing": r.scans.missing}
            for r in robots
        ],
        "planning": core.planning.summary(),
        "center_stalls": {"count": core.stalls, "seconds": round(core.stalled_s, 1)},
        "memory_mb": core.memory_mb(),
        "messages": {
            "received": c.received, "rejected": c.rejected, "bytes": c.bytes, "stale": c.stale,
            "scans": c.scans, "statuses": c.statuses, "rejected_by_reason": dict(c.rejected_by_reason),
            "duplicates": c.duplicates, "scans_missing": sum(r.scans.missing for r in robots),
            "per_robot_per_min": {rid: c.by_robot[rid] / minutes for rid in sorted(c.by_robot)},
            "bytes_per_robot_per_min": {rid: c.bytes_by_robot[rid] / minutes for rid in sorted(c.bytes_by_robot)},
        },
        "method": core.params.method,
        "seed": None,
        "scene": None,
        "robots_count": len(robots),
    }
    if extra:
        metrics.update(extra)
    return metrics
