"""A run's timeline from its mission events: each robot's modes, idle spans and joining, and the planning rounds.

Shared by the Gantt chart (``figures``) and the time shares (``timeshare``), which read the same events.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["RobotTimeline", "Timeline", "robot_order", "timeline"]


@dataclass
class RobotTimeline:
    """One robot's modes and idle spans over the mission (simulated seconds)."""

    robot: str
    modes: list[tuple[float, float, str]] = field(default_factory=list)
    idle: list[tuple[float, float]] = field(default_factory=list)
    switches: list[float] = field(default_factory=list)
    joined: float = 0.0
    """When it joined (its ``robot_joined`` event, else the mission's start)."""


@dataclass
class Timeline:
    """The mission's start and end (its last ``mission_finished``, else its last event), robots, planning rounds."""

    start: float
    end: float
    robots: dict[str, RobotTimeline]
    planning: list[float]


def timeline(events: Sequence[dict[str, Any]], initial_mode: str = "explorer", end: float | None = None) -> Timeline:
    """Modes, idle spans and planning rounds from a run's events.

    A robot's first mode is the ``mode`` of its ``robot_joined`` event if any, else the ``previous`` of its
    first ``mode_switched``, else ``initial_mode``. A robot is idle from ``robot_idle`` to its next
    ``robot_busy`` (or the mission's end). ``end``: the mission's end when the caller knows it better than
    the events do (they may stop before it).
    """
    events = sorted(events, key=lambda e: float(e.get("t", 0.0)))
    start = next((float(e["t"]) for e in events if e["type"] == "mission_started"),
                 float(events[0]["t"]) if events else 0.0)
    if end is None:
        end = next((float(e["t"]) for e in reversed(events) if e["type"] == "mission_finished"),
                   float(events[-1]["t"]) if events else 0.0)
    first_mode: dict[str, str] = {}
    joined: dict[str, float] = {}
    for e in events:
        r = e.get("robot")
        if e["type"] == "robot_joined" and r is not None:
            joined.setdefault(r, float(e["t"]))
            if e.get("mode"):
                first_mode.setdefault(r, str(e["mode"]))
        elif e["type"] == "mode_switched" and r is not None and e.get("previous"):
            first_mode.setdefault(r, str(e["previous"]))
    robots = sorted({e["robot"] for e in events if isinstance(e.get("robot"), str)}, key=robot_order)
    since = {r: joined.get(r, start) for r in robots}
    out = {r: RobotTimeline(r, joined=since[r]) for r in robots}
    mode = {r: first_mode.get(r, initial_mode) for r in robots}
    idle_since: dict[str, float] = {}
    planning = []
    for e in events:
        t, r, kind = float(e["t"]), e.get("robot"), e["type"]
        if kind == "planning_round":
            planning.append(t)
        if r not in out:
            continue
        if kind == "mode_switched":
            if t > since[r]:
                out[r].modes.append((since[r], t, mode[r]))
            mode[r], since[r] = str(e.get("mode", mode[r])), t
            out[r].switches.append(t)
        elif kind == "robot_idle":
            idle_since.setdefault(r, t)
        elif kind == "robot_busy" and r in idle_since:
            t0 = idle_since.pop(r)
            if t > t0:
                out[r].idle.append((t0, t))
    for r in robots:
        if end > since[r]:
            out[r].modes.append((since[r], end, mode[r]))
        if r in idle_since and end > idle_since[r]:
            out[r].idle.append((idle_since[r], end))
    return Timeline(start, end, out, planning)


def robot_order(rid: str) -> tuple[int, str]:
    digits = "".join(c for c in rid if c.isdigit())
    return (int(digits) if digits else 0, rid)
