"""The ``Assigner`` plug-in point: who does which new task, in which order.

An assignment round sees each robot's *end point* (the last unfinished task of its path, or its pose
when the path is done) and the new tasks, plus a travel-cost matrix over all of them. It returns, per
robot, an ordered list of task indices to append to that robot's path. Tasks it leaves out are dropped
for this round (they come back in a later one if still useful).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from protocol import Mode, TaskKind

from .travel import leg_seconds


@dataclass(frozen=True)
class RobotSlot:
    id: str
    xy: np.ndarray  # (2,) end point of its current path
    mode: Mode  # mode at that end point
    remaining: int  # unfinished tasks already on its path
    hungry: bool  # it asked for work (its path is about to end)
    speeds: dict[Mode, float]
    transit: tuple[float, float] | None = None
    """``(approach_m, switch_s)`` when a reconstructor drives far routes arm tucked (center/core/transit.py):
    the last ``approach_m`` at reconstructor speed, the rest at explorer speed, two switches of ``switch_s``."""
    focus: int | None = None
    """The object its path ends at (its last task reconstructs it), None otherwise: the NBO baseline keeps
    scanning that object while it has views left."""
    switch_s: float = 0.0
    """Seconds a mode switch costs it (0 where robots keep their mode): what a leg pays when the robot arrives
    in one mode for a task of the other (the transit's own switches are ``transit[1]``)."""

    def travel_seconds(self, metres: np.ndarray, mode: Mode, arriving: Mode | None = None) -> np.ndarray:
        """Seconds to drive ``metres`` (any shape) to tasks run in ``mode``, arriving in ``arriving`` (``mode``
        by default: a leg between two tasks of one mode): what assigners weigh instead of metres, since a
        reconstructor's far route is mostly driven at explorer speed when it transits, and a robot that arrives
        in the other mode pays the switch (``travel.leg_seconds``)."""
        arriving = mode if arriving is None else arriving
        v_r = max(float(self.speeds.get(Mode.RECONSTRUCTOR, 1.0)), 1e-6)
        v_e = max(float(self.speeds.get(Mode.EXPLORER, 1.0)), 1e-6)
        approach, switch_s = self.transit if self.transit is not None else (None, self.switch_s)
        return leg_seconds(metres, arriving is Mode.RECONSTRUCTOR, mode is Mode.RECONSTRUCTOR, v_e, v_r, switch_s,
                           approach)


@dataclass(frozen=True)
class TaskSlot:
    kind: TaskKind
    xy: np.ndarray  # (2,)
    mode: Mode | None = None  # the mode it runs in when a method overrides the kind's own
    instance: int | None = None  # reconstruction: the object it scans

    @property
    def run_mode(self) -> Mode:
        return self.mode if self.mode is not None else self.kind.mode


@dataclass(frozen=True)
class AssignmentProblem:
    robots: list[RobotSlot]
    tasks: list[TaskSlot]
    cost: np.ndarray
    """(R+T, R+T) travel distances in metres, robots first then tasks; np.inf = unreachable."""
    synchronous: bool = False
    """Every robot waits for this round's slowest tour before the next round (NoFlow, Dong, NBO): the round's
    makespan is the fleet's. In the task-flow a robot running low asks for the next round, so an uneven
    round is evened out by the next one (the MDMTSP runs its move search only on synchronous rounds)."""

    def __post_init__(self) -> None:
        n = len(self.robots) + len(self.tasks)
        if self.cost.shape != (n, n):
            raise ValueError(f"cost matrix {self.cost.shape} does not match {n} nodes")


@dataclass(frozen=True)
class Assignment:
    tours: dict[str, list[int]]  # robot id -> ordered task indices

    def assigned(self) -> set[int]:
        return {t for tour in self.tours.values() for t in tour}


class Assigner(Protocol):
    name: str

    def assign(self, problem: AssignmentProblem) -> Assignment: ...
