"""Greedy baseline with the paper's single-type constraint, for the assignment comparisons.

Modes are split as in :func:`~.mdmtsp.initial_modes` (task proportion, current modes preferred); then
robots take turns claiming the nearest reachable task of their mode from their tour's end (an
auction, like :class:`~.nearest.NearestRobotAssigner`). No clustering, no SA, no TSP: the yardstick
the modified MDMTSP solver must beat.
"""

from __future__ import annotations

import numpy as np

from protocol import Mode

from .base import Assignment, AssignmentProblem
from .mdmtsp import initial_modes


class GreedyModeAssigner:
    name = "greedy"

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed

    def assign(self, problem: AssignmentProblem) -> Assignment:
        r = len(problem.robots)
        tours: dict[str, list[int]] = {rb.id: [] for rb in problem.robots}
        if r == 0 or not problem.tasks:
            return Assignment(tours)
        cost = np.asarray(problem.cost, dtype=np.float64)
        is_exp = np.array([t.run_mode == Mode.EXPLORER for t in problem.tasks])
        flags = initial_modes([rb.mode for rb in problem.robots], int(is_exp.sum()), int((~is_exp).sum()),
                              np.random.default_rng(self.seed))
        unassigned = np.ones(len(problem.tasks), dtype=bool)
        position = np.arange(r)
        active = np.ones(r, dtype=bool)
        order = sorted(range(r), key=lambda i: (not problem.robots[i].hungry, problem.robots[i].remaining, i))
        while unassigned.any() and active.any():
            for i in order:
                if not active[i]:
                    continue
                d = np.where(unassigned & (is_exp == flags[i]), cost[position[i], r:], np.inf)
                j = int(np.argmin(d))
                if not np.isfinite(d[j]):
                    active[i] = False
                    continue
                tours[problem.robots[i].id].append(j)
                unassigned[j] = False
                position[i] = r + j
        return Assignment(tours)
