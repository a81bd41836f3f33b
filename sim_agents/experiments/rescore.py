"""Score saved runs again against this build's ground truth (or at another τ), without running them.

Why: O-Comp and O-RMS are computed once, at a mission's end, against the scene's ground-truth samples.
When the ground truth changes (session 29 left out the faces a camera could only see from below 0.1 m:
the undersides of bed frames) or a study wants another τ, re-running a table of record takes hours on two
cores; the run's object clouds, saved beside its detail file (``runs/<key>.clouds.npz``), take a second a
run to score again. Runs saved before the clouds were (session 29) are listed and keep their scores.

The new scores replace the old in the record (appended to ``runs.jsonl``: the latest record of a key wins)
and in the detail file's metrics, and the record notes ``rescored`` (τ, and the scores it had before).
"""

from __future__ import annotations

import gzip
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from center.evaluation.objects import DEFAULT_TAU, mean_scores, object_metrics

from .suite import load_clouds, suite_scene

__all__ = ["RescoreResult", "rescore_records"]


@dataclass
class RescoreResult:
    """What a re-scoring did: the records as they are now, which were scored again and which could not be."""

    records: list[dict[str, Any]]
    rescored: list[str] = field(default_factory=list)
    without_clouds: list[str] = field(default_factory=list)
    changes: list[tuple[str, float | None, float | None]] = field(default_factory=list)
    """(key, O-Comp before, O-Comp now) of every run scored again."""

    def summary(self) -> str:
        diffs = [b - a for _, a, b in self.changes if a is not None and b is not None]
        mean = f", O-Comp {np.mean(diffs):+.2f} points on average" if diffs else ""
        missing = (f"; {len(self.without_clouds)} saved without their object clouds keep their scores"
                   if self.without_clouds else "")
        return f"rescored {len(self.rescored)} runs{mean}{missing}"


def _finite_or_none(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def rescore_records(out_dir: Path, records: Sequence[dict[str, Any]], tau: float = DEFAULT_TAU) -> RescoreResult:
    """Score every finished run of ``records`` whose clouds were saved again (see the module docstring)."""
    out_dir = Path(out_dir)
    result = RescoreResult(records=[])
    appended: list[dict[str, Any]] = []
    now: dict[int, dict[str, Any]] = {}
    # scene by scene (``suite_scene`` keeps four): every method's run of one scene is scored before the next
    for i in sorted(range(len(records)), key=lambda i: (str(records[i].get("size")), int(records[i].get("seed", 0)))):
        rec = records[i]
        name = rec.get("clouds")
        path = out_dir / "runs" / str(name)
        now[i] = rec
        if rec.get("status") != "ok":
            continue
        if not name or not path.exists():
            result.without_clouds.append(rec["key"])
            continue
        clouds, matching = load_clouds(path)
        scene = suite_scene(rec["size"], int(rec["seed"]))
        truth = {int(inst): np.asarray(pts, dtype=np.float64) for inst, pts in scene.gt_samples.items()}
        categories = {int(o.instance_id): o.category for o in scene.objects}
        scores = object_metrics(clouds, truth, tau, matching=matching)  # type: ignore[arg-type]
        o_comp, o_rms = mean_scores(scores) if scores else (None, None)
        objects = [{"instance": sc.instance, "category": categories.get(sc.instance, "unknown"), "o_comp": sc.o_comp,
                    "o_rms": sc.o_rms, "points": sc.points} for sc in scores]
        before = rec["metrics"]
        figures = {"o_comp": _finite_or_none(o_comp), "o_rms": _finite_or_none(o_rms), "o_comp_tau_m": float(tau)}
        new = {**rec, "metrics": {**before, **figures},
               "rescored": {"tau": float(tau), "o_comp_before": before.get("o_comp"),
                            "o_rms_before": before.get("o_rms")}}
        _update_detail(out_dir, rec, {**figures, "objects": objects})
        appended.append(new)
        now[i] = new
        result.rescored.append(rec["key"])
        result.changes.append((rec["key"], before.get("o_comp"), figures["o_comp"]))
    result.records = [now[i] for i in range(len(records))]
    if appended:
        with open(out_dir / "runs.jsonl", "a", encoding="utf-8") as fh:
            for rec in appended:
                fh.write(json.dumps(rec) + "\n")
    return result


def _update_detail(out_dir: Path, record: dict[str, Any], figures: dict[str, Any]) -> None:
    """The run's detail file with its metrics' object scores replaced (the per-object tables read them)."""
    name = record.get("detail")
    path = out_dir / "runs" / str(name)
    if not name or not path.exists():
        return
    with gzip.open(path, "rt", encoding="utf-8") as fh:
        detail = json.load(fh)
    detail["metrics"] = {**detail.get("metrics", {}), **figures}
    tmp = path.with_suffix(".tmp")
    with gzip.open(tmp, "wt", encoding="utf-8") as fh:
        json.dump(detail, fh)
    tmp.replace(path)
