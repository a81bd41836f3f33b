"""A simple assigner: robots take turns claiming their nearest reachable task (a greedy auction).

It stands in until the paper's modified MDMTSP solver lands. Hungry robots bid first, so a robot that
asked for work gets some; each robot then extends its tour from its last claimed task, which keeps
tours spatially coherent. With ``single_mode`` (the paper's constraint) a robot's first claim of the
round fixes the kind of task it takes. Deterministic: ties break by robot order then task index.
"""

from __future__ import annotations

import numpy as np

from .base import Assignment, AssignmentProblem


class NearestRobotAssigner:
    name = "nearest"

    def __init__(self, single_mode: bool = True) -> None:
        self.single_mode = single_mode

    def assign(self, problem: AssignmentProblem) -> Assignment:
        r = len(problem.robots)
        tours: dict[str, list[int]] = {robot.id: [] for robot in problem.robots}
        if not problem.tasks or r == 0:
            return Assignment(tours)
        cost = problem.cost
        unassigned = np.ones(len(problem.tasks), dtype=bool)
        position = np.arange(r)  # node index of each robot's current tour end
        order = sorted(range(r), key=lambda i: (not problem.robots[i].hungry, problem.robots[i].remaining, i))
        active = [True] * r
        kinds = np.array([t.kind for t in problem.tasks], dtype=object)
        committed: list[object | None] = [None] * r
        while unassigned.any() and any(active):
            for i in order:
                if not active[i] or not unassigned.any():
                    continue
                d = cost[position[i], r:].copy()
                d[~unassigned] = np.inf
                if self.single_mode and committed[i] is not None:
                    d[kinds != committed[i]] = np.inf
                j = int(np.argmin(d))
                if not np.isfinite(d[j]):
                    active[i] = False
                    continue
                tours[problem.robots[i].id].append(j)
                committed[i] = kinds[j]
                unassigned[j] = False
                position[i] = r + j
        return Assignment(tours)
