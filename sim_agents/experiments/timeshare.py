"""Where the robots' time went in a run: per task kind, driving against standing at the viewpoint, and waiting.

Why: T-C says which planner finished first, not why. Broken down, Ours' exploration on ten seeds took 10 %
more robot time than Dong's (26 % more tasks at the same ~7 s each at the viewpoint), and reconstruction was
a fifth of Ours' robot time: Ours was faster only because Dong's robots wait for each other (BENCHMARKS.md,
session 15). Every suite writes this table (``timeshare.md`` / ``.csv``) next to Tables 1-3.

A robot's time between two of its task ends (done or failed) belongs to the later task, less the spans it
reported idle; of that, driving is the time its trail's length takes at the speed of the robot's mode
(its modes from the run's timeline; the mission's default speeds), at most the time between the samples, and
the rest is standing (turning on the spot, sweeping the head, switching modes, scanning). The trail gets a
sample only when the robot has moved, so one segment between two samples may hold a stand and then a drive.
Time after a robot's last task end that it was not idle is counted as ``other``. The trail's metres are
attributed the same way, and the tasks an idle robot took from another's queue (``tasks_stolen``) are also
counted apart: on small scenes the seeds where Ours lost to Dong were the ones where it drove 1.1-2.1x Dong's
distance, and 29-34 % of Ours' metres go to stolen tasks (BENCHMARKS.md, session 31).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from center.core.params import MissionParams

from .suite import METHOD_LABELS
from .tables import Table
from .timeline import RobotTimeline, timeline

__all__ = ["KindTime", "TimeShare", "mission_end", "time_share", "timeshare_table"]

_DEFAULTS = MissionParams()

KINDS = ("exploration", "reconstruction", "turnaround")


@dataclass
class KindTime:
    """Robot-seconds spent on the tasks of one kind."""

    tasks: int = 0
    failed: int = 0
    seconds: float = 0.0
    driving_s: float = 0.0
    metres: float = 0.0

    @property
    def standing_s(self) -> float:
        return self.seconds - self.driving_s

    def add(self, other: KindTime) -> None:
        self.tasks += other.tasks
        self.failed += other.failed
        self.seconds += other.seconds
        self.driving_s += other.driving_s
        self.metres += other.metres


@dataclass
class TimeShare:
    """One run: robot-seconds (each robot from its joining to the mission's end), the share per task kind,
    waiting and the rest."""

    robot_s: float
    waiting_s: float = 0.0
    other_s: float = 0.0
    kinds: dict[str, KindTime] = field(default_factory=dict)
    stolen: KindTime = field(default_factory=KindTime)
    """The tasks (of any kind) that an idle robot took from another robot's queue, once each."""
    end_s: float = 0.0
    """When the robots stopped (:func:`mission_end`)."""
    exploration_end_s: float | None = None
    """When the run's last exploration task ended (done or failed; None: it had none). What comes after it is
    reconstruction (and waiting) alone: on small scenes Ours' last exploration task ended 10 s before Dong's
    missions did, and its objects' views took 7 s more (session 25's table, BENCHMARKS.md)."""


def _overlap(spans: list[tuple[float, float]], a: float, b: float) -> float:
    return sum(max(0.0, min(y, b) - max(x, a)) for x, y in spans)


def _mode_speeds(line: RobotTimeline | None, times: np.ndarray, explorer_speed: float,
                 reconstructor_speed: float) -> np.ndarray:
    """The speed of the robot's mode at each of ``times`` (a switch at that very time not yet made)."""
    if line is None or not line.modes:
        return np.full(len(times), explorer_speed)
    starts = np.array([t0 for t0, _, _ in line.modes])
    speed = {"explorer": explorer_speed, "reconstructor": reconstructor_speed}
    idx = np.clip(np.searchsorted(starts, times, side="left") - 1, 0, len(starts) - 1)
    return np.array([speed.get(line.modes[i][2], explorer_speed) for i in idx], dtype=np.float64)


def mission_end(detail: dict[str, Any], t_c_s: float) -> float:
    """When the run's robots stopped, in simulated seconds: its last ``mission_finished`` event (NBO x1 reports a
    T-C divided by the robot count, as the paper does; NBO x4's regions each end by themselves), else T-C."""
    ends = [float(e["t"]) for e in detail.get("events") or [] if e.get("type") == "mission_finished"]
    return max(ends) if ends else t_c_s


def time_share(detail: dict[str, Any], t_c_s: float, explorer_speed: float = _DEFAULTS.explorer_speed,
               reconstructor_speed: float = _DEFAULTS.reconstructor_speed) -> TimeShare:
    """The breakdown of one run from its saved events and trails (``runs/*.json.gz``); ``t_c_s`` its T-C in
    simulated seconds, the end when no ``mission_finished`` event says otherwise (:func:`mission_end`).
    Modes, idle spans and joining come from the run's :func:`~.timeline.timeline`."""
    t_end = mission_end(detail, t_c_s)
    events = detail.get("events") or []
    trails = detail.get("trails") or {}
    lines = timeline(events, end=t_end).robots
    ends: dict[str, list[tuple[float, str, bool, str]]] = {}
    stolen: set[str] = set()
    for e in events:
        if e.get("type") in ("task_done", "task_failed"):
            ends.setdefault(e["robot"], []).append((float(e["t"]), str(e.get("task_kind", "other")),
                                                    e["type"] == "task_done", str(e.get("task", ""))))
        elif e.get("type") == "tasks_stolen":
            stolen.update(str(t) for t in e.get("tasks") or ())
    robots = sorted(set(trails) | set(lines))
    start = {rid: min(lines[rid].joined if rid in lines else 0.0, t_end) for rid in robots}
    explored = [t for marks in ends.values() for t, kind, _, _ in marks if kind == "exploration"]
    out = TimeShare(robot_s=sum(t_end - start[rid] for rid in robots), end_s=t_end,
                    exploration_end_s=max(explored) if explored else None)
    for rid in robots:
        spans = lines[rid].idle if rid in lines else []
        out.waiting_s += _overlap(spans, start[rid], t_end)
        trail = np.asarray(trails.get(rid) or np.zeros((0, 3)), dtype=np.float64).reshape(-1, 3)
        dt = np.diff(trail[:, 0])
        dist = np.hypot(*np.diff(trail[:, 1:3], axis=0).T)
        seg_end = trail[1:, 0]
        drive = np.minimum(dt, dist / _mode_speeds(lines.get(rid), seg_end, explorer_speed, reconstructor_speed))
        prev = start[rid]
        for t, kind, ok, task_id in sorted(ends.get(rid, [])):
            busy = max(0.0, t - prev - _overlap(spans, prev, t))
            inside = (seg_end > prev) & (seg_end <= t)
            # moving aside while idle is no task's
            spent = KindTime(int(ok), int(not ok), busy, min(float(drive[inside].sum()), busy),
                             float(dist[inside].sum()))
            out.kinds.setdefault(kind, KindTime()).add(spent)
            if task_id in stolen:
                out.stolen.add(spent)
            prev = t
        out.other_s += max(0.0, t_end - prev - _overlap(spans, prev, t_end))
    return out


def _cell(k: KindTime, runs: int) -> str:
    if not k.tasks and not k.failed:
        return "–"
    per = k.seconds / max(k.tasks + k.failed, 1)
    drive = k.driving_s / max(k.tasks + k.failed, 1)
    return f"{(k.tasks + k.failed) / runs:.1f} × {per:.1f} s ({drive:.1f} driving + {per - drive:.1f} standing)"


def timeshare_table(records: Sequence[dict[str, Any]], load: Callable[[dict[str, Any]], dict[str, Any] | None],
                    methods: Sequence[str], sizes: Sequence[str], robots: int) -> Table:
    """Per method and size class, over the runs whose details are saved: tasks per run of each kind with the
    seconds each took (driving + standing), and the share of the robot time each kind, waiting and the rest
    took (pooled over the runs)."""
    header = ["Scenes", "Method", "Exploration: tasks/run × s", "Reconstruction: tasks/run × s",
              "Share: exploration / reconstruction / turnaround / waiting / other",
              "Last exploration task ends / mission ends", "Turning in place",
              "Stolen tasks: tasks/run, share of the metres driven", "n"]
    table = Table("Where the robot time goes, by method and size class", header)
    for size in sizes:
        for method in methods:
            shares, turning = [], []
            for r in records:
                if r.get("status") != "ok" or r["method"] != method or r["size"] != size or r["robots"] != robots:
                    continue
                detail = load(r)
                if detail is not None:
                    shares.append(time_share(detail, float(r["metrics"]["t_c_min"]) * 60.0))
                    turning.append(r["metrics"].get("turning_in_place_s"))
            if not shares:
                continue
            total = sum(s.robot_s for s in shares) or 1.0
            kinds = {k: KindTime() for k in KINDS}
            stolen = KindTime()
            for s in shares:
                stolen.add(s.stolen)
                for name, k in s.kinds.items():
                    kinds.setdefault(name, KindTime()).add(k)
            metres = sum(k.metres for k in kinds.values())
            waiting, other = sum(s.waiting_s for s in shares), sum(s.other_s for s in shares)
            parts = [kinds[k].seconds for k in KINDS] + [waiting, other]
            # lockstep runs count their bodies' in-place turns (``turning_in_place_s``); older runs do not
            turned = float(sum(turning)) if turning and None not in turning else None
            ends = [(sh.exploration_end_s, sh.end_s) for sh in shares if sh.exploration_end_s is not None]
            ex_end, end = np.mean(ends, axis=0) if ends else (None, None)
            table.rows.append([size, METHOD_LABELS.get(method, method), _cell(kinds["exploration"], len(shares)),
                               _cell(kinds["reconstruction"], len(shares)),
                               " / ".join(f"{100 * p / total:.0f} %" for p in parts),
                               "–" if ex_end is None else f"{ex_end:.0f} / {end:.0f} s",
                               "–" if turned is None else f"{100 * turned / total:.0f} %",
                               "–" if not stolen.tasks + stolen.failed else
                               f"{(stolen.tasks + stolen.failed) / len(shares):.1f}, "
                               f"{100 * stolen.metres / max(metres, 1e-9):.0f} %", str(len(shares))])
            row: dict[str, Any] = {"scenes": size, "method": method, "robots": robots, "n": len(shares),
                                   "robot_s": total, "waiting_s": waiting, "other_s": other, "turning_s": turned,
                                   "exploration_end_s": None if ex_end is None else float(ex_end),
                                   "end_s": None if end is None else float(end), "metres": metres,
                                   "stolen_tasks": stolen.tasks + stolen.failed, "stolen_s": stolen.seconds,
                                   "stolen_metres": stolen.metres}
            for name, k in kinds.items():
                row.update({f"{name}_tasks": k.tasks, f"{name}_failed": k.failed, f"{name}_s": k.seconds,
                            f"{name}_driving_s": k.driving_s, f"{name}_standing_s": k.standing_s,
                            f"{name}_metres": k.metres})
            table.csv_rows.append(row)
    table.notes = [f"{robots} robots. Tasks per run count done and failed ones. A robot's time between two of its "
                   "task ends belongs to the later task, less the spans it was idle; driving = the length of its "
                   "trail over its mode's speed, standing = the rest (turning, head sweeps, mode switches, scans). "
                   "Shares are of the robots' time from joining to the mission's end (robots × T-C, but NBO×1's "
                   "one robot's whole mission), pooled over the runs; other = not idle after a robot's last task. "
                   "Last exploration task ends / mission ends: means over the runs with an exploration task, in "
                   "simulated seconds (the robots' stop, not NBO×1's divided T-C); what lies between is "
                   "reconstruction and waiting alone. "
                   "Turning in place (toward a waypoint, to a view's heading, all round: part of driving and of "
                   "standing) is counted by the simulated bodies, lockstep runs only (– where a run lacks it). "
                   "Stolen tasks: those an idle robot took from another's queue (done or failed, once each), and "
                   "their share of the metres the trails drove (a task's metres: its robot's trail since its "
                   "previous task end)."]
    return table
