"""Greedy baseline with the paper's single-type constraint, for the assignment comparisons.

Modes are split as in :func:`~.mdmtsp.initial_modes` (task proportion, current modes preferred); then
robots take turns claiming the nearest reachable task of their mode from their tour's end (an
auction, like :class:`~.nearest.NearestRobotAssigner`). No clustering, no SA, no TSP: the yardstick
the modified MDMTSP solver must beat.

The split is kept as drawn, with no search: on a planning map in parts it can give a mode only robots
that reach none of that mode's tasks, and those tasks then stay unassigned this round (the MDMTSP's
annealing pays for each such task, ``_Evaluator.dropped_cost``, and so prefers a split that reaches them).
"""

from __future__ import annotations

import numpy as np

from protocol import Mode

from .base import Assignment, AssignmentProblem
from .claims import claim_in_turns, hungry_first
from .mdmtsp import initial_modes


class GreedyModeAssigner:
    name = "greedy"

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed

    def assign(self, problem: AssignmentProblem) -> Assignment:
        if not problem.robots or not problem.tasks:
            return claim_in_turns(problem, [])
        is_exp = np.array([t.run_mode == Mode.EXPLORER for t in problem.tasks])
        flags = initial_modes([rb.mode for rb in problem.robots], int(is_exp.sum()), int((~is_exp).sum()),
                              np.random.default_rng(self.seed))
        return claim_in_turns(problem, hungry_first(problem),
                              lambda i, d: np.where(is_exp == flags[i], d, np.inf))
