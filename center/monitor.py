"""Live views for the web monitor: a compact mission snapshot, the occupancy grid, the event feed.

Why a module of its own (and not the REST views): the monitor streams several snapshots a second for
as long as a browser stays open, so each one carries only what changed since the client's last one
(events after a sequence number, trail points after an index); the REST views stay whole and simple.

``MonitorFeed`` listens to the mission's ``EventLog``: it numbers every event under its own lock (the
service thread appends while the API thread reads) and keeps each robot's mode timeline, the Gantt
chart of modes (paper Fig. 9), from the ``robot_joined`` / ``mode_switched`` / ``robot_lost`` events.
"""

from __future__ import annotations

import base64
import threading
from collections import deque
from typing import Any

import numpy as np

from protocol import Mode

from .core.events import EventLog
from .core.mission import MissionCore
from .core.robots import RobotRecord

LOST = "lost"
"""The timeline's third state, besides the two modes: no status from the robot."""


class MonitorFeed:
    """Numbered recent events and per-robot mode timelines, fed by an ``EventLog`` listener."""

    def __init__(self, events: EventLog, keep: int = 2000) -> None:
        self._lock = threading.Lock()
        self._events: deque[dict[str, Any]] = deque(maxlen=keep)
        self._seq = 0
        self._modes: dict[str, list[tuple[float, str]]] = {}
        self._mode_of: dict[str, str] = {}
        events.listeners.append(self._on_event)

    def _on_event(self, event: dict[str, Any]) -> None:
        with self._lock:
            self._seq += 1
            self._events.append({"seq": self._seq, **event})
            robot, kind, t = event.get("robot"), event["type"], float(event["t"])
            if robot is None:
                return
            if kind == "robot_joined":
                self._mode_of[robot] = str(Mode.EXPLORER)  # a RobotRecord starts as an explorer
                self._modes.setdefault(robot, []).append((t, self._mode_of[robot]))
            elif kind == "mode_switched":
                self._mode_of[robot] = str(event["mode"])
                self._append(robot, t, self._mode_of[robot])
            elif kind == "robot_lost":
                self._append(robot, t, LOST)
            elif kind == "robot_back":
                self._append(robot, t, self._mode_of.get(robot, str(Mode.EXPLORER)))

    def _append(self, robot: str, t: float, state: str) -> None:
        timeline = self._modes.setdefault(robot, [])
        if timeline and timeline[-1][1] == state:
            return
        if timeline and timeline[-1][0] == t:
            timeline[-1] = (t, state)  # a switch at the instant of joining replaces the default mode
        else:
            timeline.append((t, state))

    @property
    def seq(self) -> int:
        with self._lock:
            return self._seq

    def since(self, seq: int, limit: int = 500) -> list[dict[str, Any]]:
        """Events numbered above ``seq``, oldest first, at most the newest ``limit`` of them."""
        with self._lock:
            if seq >= self._seq:
                return []
            new = [e for e in self._events if e["seq"] > seq]
        return new[-limit:]

    def timelines(self) -> dict[str, list[tuple[float, str]]]:
        """Per robot: (sim time, mode or ``lost``) at every change, the first entry at joining."""
        with self._lock:
            return {robot: list(changes) for robot, changes in self._modes.items()}


def _round_xy(points: Any) -> list[list[float]]:
    return [[round(float(x), 2), round(float(y), 2)] for x, y in points]


def _robot_live(robot: RobotRecord, trail_from: int, with_done: bool) -> dict[str, Any]:
    start = trail_from if 0 <= trail_from <= len(robot.trail) else 0
    queued = []
    for task in robot.path[robot.task_index :]:
        queued.append({"id": task.id, "kind": str(task.kind), "x": round(task.x, 2), "y": round(task.y, 2),
                       "theta": round(task.theta, 3), "route": _round_xy(task.route)})
    view: dict[str, Any] = {
        "id": robot.id, "x": round(robot.x, 3), "y": round(robot.y, 3), "theta": round(robot.theta, 3),
        "mode": str(robot.mode), "state": str(robot.state), "lost": robot.lost,
        "path_revision": robot.revision, "tasks_done": robot.tasks_done,
        "tasks_failed": sum(1 for t in robot.path[: robot.task_index] if t.id in robot.failed),
        "tasks_total": len(robot.path), "queued": queued, "distance_m": round(robot.distance_m, 2),
        "mode_switches": robot.mode_switches,
        "trail_from": start, "trail": _round_xy((x, y) for _, x, y in robot.trail[start:]),
        "trail_len": len(robot.trail),
    }
    if with_done:
        view["done"] = [{"id": t.id, "kind": str(t.kind), "x": round(t.x, 2), "y": round(t.y, 2),
                         "failed": t.id in robot.failed} for t in robot.path[: robot.task_index]]
    return view


def monitor_snapshot(core: MissionCore, feed: MonitorFeed, events_after: int = 0,
                     trail_from: dict[str, int] | None = None, event_limit: int = 500) -> dict[str, Any]:
    """One frame of the live stream; ``events_after`` 0 means a new client (it also gets done tasks)."""
    trail_from = trail_from or {}
    if events_after > feed.seq:  # a client of an earlier center process: start it afresh
        events_after, trail_from = 0, {}
    full = events_after <= 0
    robots = [_robot_live(r, trail_from.get(r.id, 0), full) for r in sorted(core.robots.values(), key=lambda r: r.id)]
    planning = core.planning.summary()
    events = feed.since(events_after, event_limit)
    return {
        "seq": events[-1]["seq"] if events else max(events_after, 0),
        "mission_id": core.params.mission_id, "state": str(core.state), "method": core.params.method,
        "sim_time_s": round(core.now, 3),
        "started_at_s": core.started_at, "mission_time_s": round(core.mission_time_s(), 3),
        "explored_fraction": core.explored_fraction(),
        "explored_m2": round(core.map.known_free_area_m2(), 3),
        "map_version": core.counters.scans,
        "tasks_done": sum(r["tasks_done"] for r in robots), "tasks_total": sum(r["tasks_total"] for r in robots),
        "distance_m": round(sum(r["distance_m"] for r in robots), 2),
        "planning_rounds": planning["rounds"], "latency_ms_median": planning["latency_ms_median"],
        "messages_received": core.counters.received, "messages_rejected": core.counters.rejected,
        "end_reason": core.end_reason,
        "robots": robots,
        "modes": _timelines(core, feed),
        "events": events,
    }


def _timelines(core: MissionCore, feed: MonitorFeed) -> dict[str, list[list[Any]]]:
    """The feed's timelines; a robot that joined before the feed listened starts in its current mode."""
    known = feed.timelines()
    out: dict[str, list[list[Any]]] = {}
    for rid, robot in sorted(core.robots.items()):
        changes = known.get(rid) or [(robot.joined_at, LOST if robot.lost else str(robot.mode))]
        out[rid] = [[round(t, 3), m] for t, m in changes]
    return out


def map_grid(core: MissionCore, margin_cells: int = 20) -> dict[str, Any]:
    """The known part of the fused occupancy grid as base64 uint8 cells (0 unknown, 1 free, 2 occupied).

    Row 0 is the lowest y (the grid's own order; the page flips it when drawing). A margin of unknown
    cells around the known window lets the page show where the map may still grow.
    """
    grid = core.map.combined()
    win = grid.known_bbox()
    if win is None:
        return {"width": 0, "height": 0, "resolution": grid.resolution, "origin_x": 0.0, "origin_y": 0.0,
                "version": core.counters.scans, "cells": ""}
    h, w = grid.shape
    y0, y1 = max(0, win[0] - margin_cells), min(h, win[1] + margin_cells)
    x0, x1 = max(0, win[2] - margin_cells), min(w, win[3] + margin_cells)
    cells = np.ascontiguousarray(grid.state((y0, y1, x0, x1)), dtype=np.uint8)
    return {
        "width": x1 - x0, "height": y1 - y0, "resolution": grid.resolution,
        "origin_x": grid.origin_x + x0 * grid.resolution, "origin_y": grid.origin_y + y0 * grid.resolution,
        "version": core.counters.scans, "cells": base64.b64encode(cells.tobytes()).decode("ascii"),
    }
