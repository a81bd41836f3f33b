"""What the center knows of each robot: its last status, its task path and its history."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from protocol import Mode, RobotState, RobotStatus, Task, TaskKind


@dataclass
class SeqWindow:
    """Scan sequence numbers seen from one robot, for idempotent handling of duplicates and re-sends.

    Everything up to ``contiguous`` was seen; ``above`` holds what arrived beyond a gap. A gap that stays
    open while ``max_above`` later numbers arrive is given up (counted in ``skipped``), which bounds memory.
    """

    contiguous: int = -1
    above: set[int] = field(default_factory=set)
    highest: int = -1
    count: int = 0
    skipped: int = 0
    max_above: int = 4096
    max_jump: int = 1_000_000
    """A number this far beyond the highest one is not a robot's next scan (a forged or corrupt one)."""

    def plausible(self, seq: int) -> bool:
        return self.count == 0 or seq <= self.highest + self.max_jump

    def add(self, seq: int) -> bool:
        """Record ``seq``; False when it was seen before (a duplicate)."""
        if self.count == 0 and self.contiguous < 0:
            self.contiguous = seq - 1  # numbering starts where the robot's first scan does
        if seq <= self.contiguous or seq in self.above:
            return False
        self.count += 1
        self.highest = max(self.highest, seq)
        if seq == self.contiguous + 1:
            self.contiguous = seq
            while self.contiguous + 1 in self.above:
                self.contiguous += 1
                self.above.discard(self.contiguous)
        else:
            self.above.add(seq)
            if len(self.above) > self.max_above:
                low = min(self.above)
                self.skipped += low - self.contiguous - 1
                self.contiguous = low
                self.above.discard(low)
                while self.contiguous + 1 in self.above:
                    self.contiguous += 1
                    self.above.discard(self.contiguous)
        return True

    @property
    def missing(self) -> int:
        """Numbers below the highest one seen that never arrived (so far)."""
        return self.skipped + max(0, self.highest - self.contiguous - len(self.above))


@dataclass
class RobotRecord:
    id: str
    x: float
    y: float
    theta: float
    mode: Mode = Mode.EXPLORER
    state: RobotState = RobotState.STARTING
    joined_at: float = 0.0
    last_seen: float = 0.0
    last_seq: int = -1
    path: list[Task] = field(default_factory=list)
    revision: int = -1
    acked_revision: int = -1
    task_index: int = 0
    failed: set[str] = field(default_factory=set)
    failed_at: float = -math.inf
    """When its latest task failed (it stopped against something on the route)."""
    distance_m: float = 0.0
    busy_s: float = 0.0
    idle_s: float = 0.0
    mode_switches: int = 0
    lost: bool = False
    idle_since: float | None = None
    trail: list[tuple[float, float, float]] = field(default_factory=list)
    planned_key: tuple[int, int] | None = None
    scans: SeqWindow = field(default_factory=SeqWindow)
    token_gone_at: float | None = None
    """When its liveliness token went away (None: present, or never seen)."""
    path_sent_at: float = -1e9
    scans_taken: int = 0
    """The robot's latest scan number, as its last status says (0: none, or an agent that does not say)."""

    @property
    def remaining(self) -> int:
        return max(0, len(self.path) - self.task_index)

    @property
    def driving(self) -> bool:
        """Still on its way to its task in progress (not yet taking it)."""
        return self.remaining > 0 and self.state is RobotState.MOVING

    @property
    def tasks_done(self) -> int:
        return sum(1 for t in self.path[: self.task_index] if t.id not in self.failed)

    def is_idle(self) -> bool:
        """Finished every task it was given, and has seen its latest path."""
        return self.remaining == 0 and self.acked_revision >= self.revision and self.state is RobotState.IDLE

    def scans_in(self) -> bool:
        """Every scan the robot says it took has arrived (False when it does not say)."""
        return self.scans_taken > 0 and self.scans.contiguous >= self.scans_taken

    def end_point(self) -> tuple[np.ndarray, Mode]:
        """Where its path ends (and in which mode): the start of anything appended to it."""
        if self.remaining > 0:
            last = self.path[-1]
            return np.array([last.x, last.y]), last.run_mode
        return np.array([self.x, self.y]), self.mode

    def focus_instance(self) -> int | None:
        """The object its path ends at: that of its last task when it reconstructs one."""
        if not self.path or self.path[-1].kind is not TaskKind.RECONSTRUCTION:
            return None
        return self.path[-1].target_instance

    def apply_status(self, status: RobotStatus) -> bool:
        """Take a status if it is newer than what we have (duplicates/out-of-order are ignored)."""
        if status.seq <= self.last_seq and status.sim_time <= self.last_seen:
            return False
        self.last_seq = status.seq
        self.last_seen = max(self.last_seen, status.sim_time)
        self.x, self.y, self.theta = status.pose.x, status.pose.y, status.pose.theta
        self.mode = status.mode
        self.state = status.state
        self.distance_m = status.distance_m
        self.busy_s = status.busy_s
        self.idle_s = status.idle_s
        self.mode_switches = status.mode_switches
        self.scans_taken = status.scans_taken
        if status.path_revision == self.revision:
            self.task_index = min(max(self.task_index, status.task_index), len(self.path))
        self.acked_revision = max(self.acked_revision, status.path_revision)
        self.failed.update(status.failed_task_ids)
        if not self.trail or self.trail[-1][1:] != (self.x, self.y):
            self.trail.append((status.sim_time, self.x, self.y))
        return True
