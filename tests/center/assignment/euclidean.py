"""Small assignment problems on the plane (straight-line costs), shared by the assigner tests."""

from __future__ import annotations

import numpy as np

from center.assignment import AssignmentProblem, RobotSlot, TaskSlot
from protocol import Mode, TaskKind

SPEEDS = {Mode.EXPLORER: 0.6, Mode.RECONSTRUCTOR: 0.2}


def euclidean_problem(robot_xy: np.ndarray, task_xy: np.ndarray,
                      kinds: list[TaskKind] | None = None) -> AssignmentProblem:
    """Robots r0.. (explorers, hungry, empty paths) and tasks (exploration unless ``kinds``) at these points."""
    kinds = kinds or [TaskKind.EXPLORATION] * len(task_xy)
    pts = np.vstack([robot_xy, task_xy])
    cost = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    robots = [RobotSlot(f"r{i}", xy, Mode.EXPLORER, 0, True, SPEEDS) for i, xy in enumerate(robot_xy)]
    return AssignmentProblem(robots, [TaskSlot(k, xy) for k, xy in zip(kinds, task_xy, strict=True)], cost)
