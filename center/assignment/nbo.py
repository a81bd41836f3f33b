"""Liu et al. 2018's next-best-object guidance as an assigner (the NBO baselines).

Liu, Xu et al., "Object-aware guidance for autonomous scene reconstruction" (TOG 37(4), 2018): a single
robot picks an object of interest among those glimpsed so far (the next best object), scans it finely
with one next best view after another until it is complete, and only then moves on to the next object;
exploring is what happens on the way. As an assigner, one decision at a time:

1. the robot's *object of interest* (the object of its last reconstruction task) while it still has
   views: the nearest of them (the NBV loop: the object is re-assessed after every view);
2. otherwise the next best object: the nearest view of any object waiting (objects glimpsed anywhere
   pull the robot over, before any exploration);
3. otherwise the nearest exploration viewpoint (the next best view by travel cost).

Each robot gets one task a round: the next one is chosen once the last one's scan is in, as the method's
greedy loop does, so it never holds a tour planned ahead. With several robots they take turns (it is
meant for one robot per mission: NBO x1, or one per region: NBO x4). How this differs from Liu et al.:
objects and their views come from this project's reconstruction-task generator (paper section 4.2:
incompleteness scores on a completed shape) rather than Liu's objectness segmentation and model-driven
NBV with shape retrieval; "next best" is the nearest by travel cost rather than their objectness and
information-gain score; the robot is the same simulated robot as Ours' (both modes).
"""

from __future__ import annotations

import numpy as np

from protocol import TaskKind

from .base import Assignment, AssignmentProblem
from .claims import hungry_first


class NextBestObjectAssigner:
    name = "nbo"

    def assign(self, problem: AssignmentProblem) -> Assignment:
        robots, tasks = problem.robots, problem.tasks
        tours: dict[str, list[int]] = {robot.id: [] for robot in robots}
        if not robots or not tasks:
            return Assignment(tours)
        r = len(robots)
        cost = np.asarray(problem.cost, dtype=np.float64)
        is_object = np.array([t.kind is TaskKind.RECONSTRUCTION for t in tasks], dtype=bool)
        instance = np.array([-1 if t.instance is None else t.instance for t in tasks], dtype=np.int64)
        free = np.ones(len(tasks), dtype=bool)
        for i in hungry_first(problem):
            d = np.where(free, cost[i, r:], np.inf)
            focus = robots[i].focus
            of_focus = is_object & (instance == focus) if focus is not None else np.zeros_like(is_object)
            for choice in (of_focus, is_object, ~is_object):
                row = np.where(choice, d, np.inf)
                j = int(np.argmin(row))
                if np.isfinite(row[j]):
                    tours[robots[i].id].append(j)
                    free[j] = False
                    break
        return Assignment(tours)
