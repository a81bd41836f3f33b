"""Liu et al. 2018's next-best-object guidance as an assigner (the NBO baselines).

Liu, Xu et al., "Object-aware guidance for autonomous scene reconstruction" (TOG 37(4), 2018): a single
robot explores, and any object glimpsed on the way pulls it over to be scanned before it explores on.
As an assigner: each robot's tour takes the reconstruction tasks first, nearest first from where it is,
then the exploration viewpoints, nearest first (the next best view by travel cost). With several robots
they claim tasks in turns (it is meant for one robot per mission: NBO x1, or one per region: NBO x4).
"""

from __future__ import annotations

import numpy as np

from protocol import TaskKind

from .base import Assignment, AssignmentProblem


class NextBestObjectAssigner:
    name = "nbo"

    def assign(self, problem: AssignmentProblem) -> Assignment:
        r = len(problem.robots)
        tours: dict[str, list[int]] = {robot.id: [] for robot in problem.robots}
        if r == 0 or not problem.tasks:
            return Assignment(tours)
        is_object = np.array([t.kind is TaskKind.RECONSTRUCTION for t in problem.tasks])
        free = np.ones(len(problem.tasks), dtype=bool)
        position = list(range(r))
        active = [True] * r
        while free.any() and any(active):
            for i in range(r):
                if not active[i] or not free.any():
                    continue
                d = problem.cost[position[i], r:].copy()
                d[~free] = np.inf
                if np.isfinite(d[is_object]).any():  # an object waiting: it comes first
                    d[~is_object] = np.inf
                j = int(np.argmin(d))
                if not np.isfinite(d[j]):
                    active[i] = False
                    continue
                tours[problem.robots[i].id].append(j)
                free[j] = False
                position[i] = r + j
        return Assignment(tours)
