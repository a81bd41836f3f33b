"""What became of a run's fill views, and how much robot time each outcome took.

A fill view (``MissionParams.recon_fill_idle``) counts as busy time in T-LB whether or not it ends in a scan:
the robot may be cut off by the mission's end (``fill_cut``) or give the view up for work (``fill_yielded``)
on the way. This splits the time robots spent on fill views by outcome, so that a lower T-LB can be told
apart from robots driving to views they never reach (BENCHMARKS.md, sessions 16 and 18).

    python -m sim_agents.experiments.fill_fates out/bench/DIR/runs/ours_large_s*_r4.json.gz
"""

from __future__ import annotations

import argparse
import gzip
import json
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .timeline import timeline

__all__ = ["FillFates", "fill_fates", "main"]

FATES = ("done", "failed", "cut", "yielded")


@dataclass
class FillFates:
    """Fill views by outcome: how many and their robot seconds; the runs' robot seconds and idle seconds."""

    count: Counter[str] = field(default_factory=Counter)
    seconds: Counter[str] = field(default_factory=Counter)
    robot_s: float = 0.0
    idle_s: float = 0.0

    def add(self, other: FillFates) -> None:
        self.count.update(other.count)
        self.seconds.update(other.seconds)
        self.robot_s += other.robot_s
        self.idle_s += other.idle_s

    def share(self, fate: str) -> float:
        """Robot time on fill views with this outcome, as a share of all robot time."""
        return self.seconds[fate] / self.robot_s if self.robot_s > 0 else 0.0

    def strict_t_lb(self) -> float:
        """T-LB with the fill time that ended in no view counted as idle."""
        if self.robot_s <= 0:
            return 0.0
        lost = sum(v for k, v in self.seconds.items() if k != "done")
        return (self.idle_s + lost) / self.robot_s


def fill_fates(events: Sequence[dict[str, Any]]) -> FillFates:
    """Split one run's fill views (``idle_filled`` events) by how they ended: the task done or failed, cut by
    the mission's end, or given up for work. A view still open at the last event is counted as cut there."""
    tl = timeline(events)
    out = FillFates(robot_s=sum(tl.end - max(tl.start, r.joined) for r in tl.robots.values()),
                    idle_s=sum(b - a for r in tl.robots.values() for a, b in r.idle))
    open_views: dict[str, float] = {}
    for e in events:
        kind, task = e.get("type"), e.get("task")
        if kind == "idle_filled" and isinstance(task, str):
            open_views[task] = float(e["t"])
        elif kind in ("task_done", "task_failed") and task in open_views:
            _close(out, "done" if kind == "task_done" else "failed", float(e["t"]) - open_views.pop(task))
        elif kind in ("fill_cut", "fill_yielded"):
            for t in e.get("tasks", ()):
                if t in open_views:
                    _close(out, "cut" if kind == "fill_cut" else "yielded", float(e["t"]) - open_views.pop(t))
    for started in open_views.values():
        _close(out, "cut", tl.end - started)
    return out


def _close(out: FillFates, fate: str, seconds: float) -> None:
    out.count[fate] += 1
    out.seconds[fate] += max(seconds, 0.0)


def _runs(paths: Iterable[Path]) -> Iterable[list[dict[str, Any]]]:
    for path in paths:
        opener = gzip.open if path.suffix == ".gz" else open
        with opener(path, "rt") as fh:
            yield json.load(fh)["events"]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run files (runs/*.json.gz of an `asyncscan bench` folder)")
    args = parser.parse_args(argv)
    total = FillFates()
    for events in _runs(args.runs):
        total.add(fill_fates(events))
    print(f"{len(args.runs)} runs; fill views " + ", ".join(f"{k} {total.count[k]}" for k in FATES))
    print("share of robot time on fill views: " + ", ".join(f"{k} {total.share(k):.4f}" for k in FATES))
    print(f"T-LB {total.idle_s / max(total.robot_s, 1e-9):.4f}; counting fill time that ended in no view as idle "
          f"{total.strict_t_lb():.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
