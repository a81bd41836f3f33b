"""Task assignment: the ``Assigner`` interface and its implementations."""

from .balanced import BalancedAssigner
from .base import Assigner, Assignment, AssignmentProblem, RobotSlot, TaskSlot
from .greedy import GreedyModeAssigner
from .mdmtsp import MDMTSPAssigner, MDMTSPParams
from .nbo import NextBestObjectAssigner
from .nearest import NearestRobotAssigner

ASSIGNERS = {"nearest": NearestRobotAssigner, "greedy": GreedyModeAssigner, "mdmtsp": MDMTSPAssigner,
             "balanced": BalancedAssigner, "nbo": NextBestObjectAssigner}


def make_assigner(name: str) -> Assigner:
    """The assigner registered under ``name`` (see ``ASSIGNERS``)."""
    try:
        return ASSIGNERS[name]()
    except KeyError:
        raise ValueError(f"unknown assigner {name!r}; choose from {sorted(ASSIGNERS)}") from None


__all__ = [
    "ASSIGNERS", "Assigner", "Assignment", "AssignmentProblem", "BalancedAssigner", "GreedyModeAssigner", "MDMTSPAssigner",
    "MDMTSPParams", "NearestRobotAssigner", "NextBestObjectAssigner", "RobotSlot", "TaskSlot", "make_assigner",
]
