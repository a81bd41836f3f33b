"""Robot records as JSON-able dicts (their path and trail are stored on their own)."""

from __future__ import annotations

from typing import Any

from protocol import Mode, RobotState

from ..core.robots import RobotRecord

_SCALARS = ("id", "x", "y", "theta", "joined_at", "last_seen", "last_seq", "revision", "acked_revision",
            "task_index", "distance_m", "busy_s", "idle_s", "mode_switches", "lost", "idle_since")


def robot_to_dict(robot: RobotRecord) -> dict[str, Any]:
    data: dict[str, Any] = {name: getattr(robot, name) for name in _SCALARS}
    data.update(mode=str(robot.mode), state=str(robot.state), failed=sorted(robot.failed))
    return data


def robot_from_dict(data: dict[str, Any]) -> RobotRecord:
    known = {name: data[name] for name in _SCALARS if name in data}
    robot = RobotRecord(**known)
    robot.mode = Mode(data.get("mode", Mode.EXPLORER))
    robot.state = RobotState(data.get("state", RobotState.IDLE))
    robot.failed = set(data.get("failed", []))
    return robot
