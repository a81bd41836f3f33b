"""Read-only views of the mission, shared by the REST API, the progress bar and the report."""

from __future__ import annotations

from typing import Any

from .mission import MissionCore
from .robots import RobotRecord


def robot_view(core: MissionCore, robot: RobotRecord) -> dict[str, Any]:
    path = []
    for i, task in enumerate(robot.path):
        path.append({"id": task.id, "kind": str(task.kind), "x": task.x, "y": task.y, "theta": task.theta,
                     "z": task.z, "phi": task.phi, "done": i < robot.task_index,
                     "failed": task.id in robot.failed})
    failed = sum(1 for t in robot.path[: robot.task_index] if t.id in robot.failed)
    total = len(robot.path)
    current = robot.path[robot.task_index].id if robot.task_index < total else None
    return {
        "id": robot.id, "pose": {"x": robot.x, "y": robot.y, "theta": robot.theta}, "mode": str(robot.mode),
        "state": str(robot.state), "lost": robot.lost, "path_revision": robot.revision,
        "acked_revision": robot.acked_revision, "path": path,
        "progress": {"tasks_done": robot.task_index - failed, "tasks_failed": failed, "tasks_total": total,
                     "current_task": current, "fraction": robot.task_index / total if total else 0.0},
        "distance_m": robot.distance_m, "busy_s": robot.busy_s, "idle_s": robot.idle_s,
        "mode_switches": robot.mode_switches, "last_seen_s": robot.last_seen,
    }


def mission_view(core: MissionCore, inbox_depth_max: int = 0) -> dict[str, Any]:
    robots = [robot_view(core, r) for r in core.robots.values()]
    c = core.counters
    return {
        "mission_id": core.params.mission_id, "state": str(core.state), "method": core.params.method,
        "sim_time_s": core.now, "mission_time_s": core.mission_time_s(),
        "explored_fraction": core.explored_fraction(), "known_free_area_m2": core.map.known_free_area_m2(),
        "robots": robots,
        "tasks_done": sum(r["progress"]["tasks_done"] for r in robots),
        "tasks_total": sum(r["progress"]["tasks_total"] for r in robots),
        "planning": core.planning.summary(),
        "messages": {"received": c.received, "rejected": c.rejected, "bytes": c.bytes,
                     "rejected_by_reason": dict(c.rejected_by_reason), "inbox_depth_max": inbox_depth_max},
        "memory_mb": core.memory_mb(),
        "end_reason": core.end_reason,
    }
