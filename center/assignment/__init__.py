"""Task assignment: the ``Assigner`` interface and its implementations."""

from .base import Assigner, Assignment, AssignmentProblem, RobotSlot, TaskSlot
from .nearest import NearestRobotAssigner

ASSIGNERS = {"nearest": NearestRobotAssigner}


def make_assigner(name: str) -> Assigner:
    """The assigner registered under ``name`` (``nearest``; ``mdmtsp`` once it lands)."""
    try:
        return ASSIGNERS[name]()
    except KeyError:
        raise ValueError(f"unknown assigner {name!r}; choose from {sorted(ASSIGNERS)}") from None


__all__ = [
    "ASSIGNERS", "Assigner", "Assignment", "AssignmentProblem", "NearestRobotAssigner", "RobotSlot",
    "TaskSlot", "make_assigner",
]
