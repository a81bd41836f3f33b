"""Reach a far reconstruction viewpoint fast: drive there arm tucked, switch to the reconstructor near it.

Why: a reconstructor drives at a third of an explorer's speed (the arm is out, the hand camera scans),
but the hand camera sees nothing useful until the object is within its range. A reconstruction task
whose route is long spends most of its time crawling past things it cannot scan. The center therefore
marks such a task with ``Task.transit_m``: the agent drives that much of the route in explorer mode (at
explorer speed, streaming head-camera frames like any explorer) and switches to the reconstructor for
the last ``approach_m`` metres. It pays only when the time saved beats the extra mode switches: none when
the robot arrives as an explorer anyway, two (tuck, untuck) when it is already a reconstructor (the
seconds: ``center/assignment/travel.py``, shared with the assigners and the tail re-assignment).

The paper does not say how a reconstructor travels between viewpoints; this is our choice, used by every
method whose robots switch modes (the NoSw/NoRe/NoEx ablations freeze modes and never transit).
"""

from __future__ import annotations

import numpy as np

from protocol import Mode, Task, TaskKind

from ..assignment.travel import leg_seconds
from ..planning.polylines import project_on_segments


def route_length(route: list[tuple[float, float]] | np.ndarray) -> float:
    pts = np.asarray(route, dtype=np.float64).reshape(-1, 2)
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) if len(pts) > 1 else 0.0


def route_remaining(route: list[tuple[float, float]] | np.ndarray, xy: tuple[float, float] | np.ndarray) -> float:
    """Metres of ``route`` left after the point on it nearest to ``xy`` (a robot part-way along it)."""
    pts = np.asarray(route, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return 0.0
    seg = np.diff(pts, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    t, dist = project_on_segments(np.asarray(xy, dtype=np.float64).reshape(1, 2), pts[:-1], seg)
    k = int(np.argmin(dist[0]))
    return float((1.0 - t[0, k]) * lengths[k] + lengths[k + 1 :].sum())


def transit_metres(length: float, arriving_as: Mode, explorer_speed: float, reconstructor_speed: float,
                   approach_m: float, switch_s: float) -> float | None:
    """Metres of a reconstruction route worth driving as an explorer, or None (drive it all as a
    reconstructor)."""
    fast = length - approach_m
    if fast <= 0.0:
        return None
    arriving = arriving_as is Mode.RECONSTRUCTOR
    speeds = (explorer_speed, reconstructor_speed, switch_s)
    tucked = leg_seconds(length, arriving, True, *speeds, approach_m)
    return round(fast, 3) if tucked < leg_seconds(length, arriving, True, *speeds, None) else None


def with_transits(path: list[Task], start: int, mode_before: Mode, explorer_speed: float,
                  reconstructor_speed: float, approach_m: float, switch_s: float) -> list[Task]:
    """``path`` with ``transit_m`` set (or cleared) on its tasks from index ``start`` on, each judged by
    the mode the robot arrives in (``mode_before`` for the first)."""
    out = list(path[:start])
    mode = mode_before
    for task in path[start:]:
        transit = None
        if task.kind is TaskKind.RECONSTRUCTION and task.run_mode is Mode.RECONSTRUCTOR:
            transit = transit_metres(route_length(task.route), mode, explorer_speed, reconstructor_speed,
                                     approach_m, switch_s)
        out.append(task if task.transit_m == transit else task.model_copy(update={"transit_m": transit}))
        mode = task.run_mode
    return out


def drive_seconds(task: Task, explorer_speed: float, reconstructor_speed: float) -> float:
    """Rough seconds to drive a task's route: its transit at explorer speed, the rest in its own mode."""
    length = route_length(task.route)
    fast = min(task.transit_m or 0.0, length)
    slow_speed = reconstructor_speed if task.run_mode is Mode.RECONSTRUCTOR else explorer_speed
    return fast / explorer_speed + (length - fast) / slow_speed
