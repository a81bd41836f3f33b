"""Task assignment: the ``Assigner`` interface and its implementations."""

from .base import Assigner, Assignment, AssignmentProblem, RobotSlot, TaskSlot
from .greedy import GreedyModeAssigner
from .mdmtsp import MDMTSPAssigner, MDMTSPParams
from .nearest import NearestRobotAssigner

ASSIGNERS = {"nearest": NearestRobotAssigner, "greedy": GreedyModeAssigner, "mdmtsp": MDMTSPAssigner}


def make_assigner(name: str) -> Assigner:
    """The assigner registered under ``name`` (``nearest``, ``greedy`` or ``mdmtsp``)."""
    try:
        return ASSIGNERS[name]()
    except KeyError:
        raise ValueError(f"unknown assigner {name!r}; choose from {sorted(ASSIGNERS)}") from None


__all__ = [
    "ASSIGNERS", "Assigner", "Assignment", "AssignmentProblem", "GreedyModeAssigner", "MDMTSPAssigner",
    "MDMTSPParams", "NearestRobotAssigner", "RobotSlot", "TaskSlot", "make_assigner",
]
