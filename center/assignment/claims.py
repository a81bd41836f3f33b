"""Turn-taking claims: the loop the simple assigners (nearest, greedy, NBO) share.

Robots take turns, in a given order, claiming the cheapest unclaimed task from the end of their tour so
far (an auction that keeps tours spatially coherent); a robot with nothing left it may take drops out.
What a robot may take is each assigner's own rule, given as a mask over its cost row.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from .base import Assignment, AssignmentProblem

Restrict = Callable[[int, np.ndarray], np.ndarray]
"""(robot index, its cost row to every task with claimed ones at inf) -> the row with forbidden ones at inf."""


def claim_in_turns(problem: AssignmentProblem, order: Sequence[int], restrict: Restrict | None = None,
                   claimed: Callable[[int, int], None] | None = None) -> Assignment:
    """Tours by turn-taking claims; ``claimed(robot, task)`` is told of every claim (for rules with state)."""
    r = len(problem.robots)
    tours: dict[str, list[int]] = {robot.id: [] for robot in problem.robots}
    if r == 0 or not problem.tasks:
        return Assignment(tours)
    cost = np.asarray(problem.cost, dtype=np.float64)
    free = np.ones(len(problem.tasks), dtype=bool)
    position = np.arange(r)  # node index of each robot's tour end
    active = np.ones(r, dtype=bool)
    while free.any() and active.any():
        for i in order:
            if not active[i] or not free.any():
                continue
            d = np.where(free, cost[position[i], r:], np.inf)
            if restrict is not None:
                d = restrict(i, d)
            j = int(np.argmin(d))
            if not np.isfinite(d[j]):
                active[i] = False
                continue
            tours[problem.robots[i].id].append(j)
            free[j] = False
            position[i] = r + j
            if claimed is not None:
                claimed(i, j)
    return Assignment(tours)


def hungry_first(problem: AssignmentProblem) -> list[int]:
    """Robots that asked for work bid first, then those with the least left; ties by robot order."""
    robots = problem.robots
    return sorted(range(len(robots)), key=lambda i: (not robots[i].hungry, robots[i].remaining, i))
