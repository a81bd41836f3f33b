"""Public response models of the REST API (internal objects never leak through it)."""

from __future__ import annotations

from pydantic import BaseModel


class PoseOut(BaseModel):
    x: float
    y: float
    theta: float


class TaskOut(BaseModel):
    id: str
    kind: str
    x: float
    y: float
    theta: float
    z: float | None = None
    phi: float | None = None
    done: bool
    failed: bool = False


class ProgressOut(BaseModel):
    tasks_done: int
    tasks_failed: int
    tasks_total: int
    current_task: str | None
    fraction: float


class RobotOut(BaseModel):
    id: str
    pose: PoseOut
    mode: str
    state: str
    lost: bool
    path_revision: int
    acked_revision: int
    path: list[TaskOut]
    progress: ProgressOut
    distance_m: float
    busy_s: float
    idle_s: float
    mode_switches: int
    last_seen_s: float


class PlanningOut(BaseModel):
    rounds: int
    latency_ms_median: float | None
    latency_ms_p95: float | None
    latency_ms_max: float | None = None
    tasks_generated: int = 0
    tasks_assigned: int = 0
    tasks_pruned: int = 0


class MessagesOut(BaseModel):
    received: int
    rejected: int
    bytes: int
    rejected_by_reason: dict[str, int]
    inbox_depth_max: int = 0


class MissionOut(BaseModel):
    mission_id: str
    state: str
    method: str
    sim_time_s: float
    mission_time_s: float
    explored_fraction: float | None
    known_free_area_m2: float
    robots: list[RobotOut]
    tasks_done: int
    tasks_total: int
    planning: PlanningOut
    messages: MessagesOut
    end_reason: str | None = None


class ObjectOut(BaseModel):
    instance: int
    category: str
    points: int
    completeness: float | None = None
    """Share of the predicted complete shape the scan explains (None until first assessed)."""
    mean_score: float | None = None
    """Mean normalised incompleteness of the predicted shape (paper section 4.2; < tau = complete)."""
    complete: bool = False
    status: str = "not assessed"
    tasks: list[str] = []
    """Reconstruction tasks generated for this object."""


class CommandOut(BaseModel):
    state: str
