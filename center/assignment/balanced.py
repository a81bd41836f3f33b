"""Dong et al. 2019's assignment, approximated: capacity-balanced task allocation, then a TSP per robot.

Dong, Xu et al., "Multi-robot collaborative dense scene reconstruction" (TOG 38(4), 2019) assign the
task viewpoints of each synchronous interval by optimal mass transport, which balances the workload
over the robots. Here that is approximated by its discrete core: every robot gets at most
``ceil(T / R)`` of the T new tasks and the total travel distance from the robots to their tasks is
minimal under that capacity (a linear assignment over robot "slots", scipy's Hungarian solver); each
robot's share is then ordered by an open TSP from its position. It ignores modes (Dong's robots have
one sensor setup), which is how the baseline runs (exploration tasks only).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linear_sum_assignment

from .base import Assignment, AssignmentProblem
from .tsp import TSPParams, solve_tsp

_UNREACHABLE = 1e9
_TSP = TSPParams(time_limit_s=None, max_kicks=200, stall_kicks_per_node=3.0)


class BalancedAssigner:
    name = "balanced"

    def assign(self, problem: AssignmentProblem) -> Assignment:
        r, t = len(problem.robots), len(problem.tasks)
        tours: dict[str, list[int]] = {robot.id: [] for robot in problem.robots}
        if r == 0 or t == 0:
            return Assignment(tours)
        cap = math.ceil(t / r)
        d = problem.cost[:r, r:]
        d = np.where(np.isfinite(d), d, _UNREACHABLE)
        slots = np.repeat(np.arange(r), cap)  # slot -> robot
        rows, cols = linear_sum_assignment(d[slots].T)  # tasks x slots
        share: dict[int, list[int]] = {i: [] for i in range(r)}
        for task, slot in zip(rows, cols, strict=True):
            robot = int(slots[slot])
            if d[robot, task] < _UNREACHABLE:
                share[robot].append(int(task))
        for i, robot in enumerate(problem.robots):
            mine = share[i]
            if not mine:
                continue
            nodes = [i] + [r + j for j in mine]
            sub = problem.cost[np.ix_(nodes, nodes)]
            order = solve_tsp(sub, start=0, closed=False, params=_TSP).order
            tours[robot.id] = [mine[k - 1] for k in order if k != 0]
        return Assignment(tours)
