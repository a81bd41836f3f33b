"""A simple assigner: robots take turns claiming their nearest reachable task (a greedy auction).

It stands in until the paper's modified MDMTSP solver lands. Hungry robots bid first, so a robot that
asked for work gets some; each robot then extends its tour from its last claimed task, which keeps
tours spatially coherent. With ``single_mode`` (the paper's constraint) a robot's first claim of the
round fixes the kind of task it takes. Deterministic: ties break by robot order then task index.
"""

from __future__ import annotations

import numpy as np

from .base import Assignment, AssignmentProblem
from .claims import claim_in_turns, hungry_first


class NearestRobotAssigner:
    name = "nearest"

    def __init__(self, single_mode: bool = True) -> None:
        self.single_mode = single_mode

    def assign(self, problem: AssignmentProblem) -> Assignment:
        kinds = np.array([t.kind for t in problem.tasks], dtype=object)
        committed: dict[int, object] = {}  # the kind of a robot's first claim of the round

        def restrict(i: int, d: np.ndarray) -> np.ndarray:
            if self.single_mode and i in committed:
                return np.where(kinds == committed[i], d, np.inf)
            return d

        return claim_in_turns(problem, hungry_first(problem), restrict,
                              lambda i, j: committed.setdefault(i, kinds[j]))
