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
from .claims import claim_in_turns


class NextBestObjectAssigner:
    name = "nbo"

    def assign(self, problem: AssignmentProblem) -> Assignment:
        is_object = np.array([t.kind is TaskKind.RECONSTRUCTION for t in problem.tasks], dtype=bool)

        def objects_first(_i: int, d: np.ndarray) -> np.ndarray:
            if np.isfinite(d[is_object]).any():  # an object waiting: it comes first
                return np.where(is_object, d, np.inf)
            return d

        return claim_in_turns(problem, range(len(problem.robots)), objects_first)
