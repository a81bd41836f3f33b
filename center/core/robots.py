"""What the center knows of each robot: its last status, its task path and its history."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from protocol import Mode, RobotState, RobotStatus, Task, TaskKind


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
    distance_m: float = 0.0
    busy_s: float = 0.0
    idle_s: float = 0.0
    mode_switches: int = 0
    lost: bool = False
    idle_since: float | None = None
    trail: list[tuple[float, float, float]] = field(default_factory=list)
    planned_key: tuple[int, int] | None = None

    @property
    def remaining(self) -> int:
        return max(0, len(self.path) - self.task_index)

    @property
    def tasks_done(self) -> int:
        return sum(1 for t in self.path[: self.task_index] if t.id not in self.failed)

    def is_idle(self) -> bool:
        """Finished every task it was given, and has seen its latest path."""
        return self.remaining == 0 and self.acked_revision >= self.revision and self.state is RobotState.IDLE

    def end_point(self) -> tuple[np.ndarray, Mode]:
        """Where its path ends (and in which mode): the start of anything appended to it."""
        if self.remaining > 0:
            last = self.path[-1]
            return np.array([last.x, last.y]), last.run_mode
        return np.array([self.x, self.y]), self.mode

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
        if status.path_revision == self.revision:
            self.task_index = min(max(self.task_index, status.task_index), len(self.path))
        self.acked_revision = max(self.acked_revision, status.path_revision)
        self.failed.update(status.failed_task_ids)
        if not self.trail or self.trail[-1][1:] != (self.x, self.y):
            self.trail.append((status.sim_time, self.x, self.y))
        return True

    def exploration_pending(self) -> list[Task]:
        """Exploration tasks given but not started (strictly after the one in progress)."""
        return [t for t in self.path[self.task_index + 1 :] if t.kind is TaskKind.EXPLORATION]
