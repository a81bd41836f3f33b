"""Public response models of the REST API (internal objects never leak through it)."""

from __future__ import annotations

from typing import Any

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
    tasks_stolen: int = 0
    tasks_filled: int = 0
    tasks_rebalanced: int = 0


class MessagesOut(BaseModel):
    received: int
    rejected: int
    bytes: int
    rejected_by_reason: dict[str, int]
    inbox_depth_max: int = 0


class MemoryOut(BaseModel):
    """What the center's maps hold in memory, MB, and the TSDF tiles paged out to disk (not in ``maps``)."""

    tsdf: float
    objects: float
    occupancy: float
    maps: float
    tsdf_paged_to_disk: float = 0.0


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
    memory_mb: MemoryOut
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
    viewpoint_candidates: int = 0
    """Candidate viewpoints its last viewpoint search generated (0: not searched, e.g. complete)."""
    viewpoint_rejections: dict[str, int] = {}
    """Candidates of that search per reason they were not taken (``center.generation.VIEW_REJECTIONS``:
    arm_height, history, too_close, inside_object, not_over_free_floor, line_of_sight, no_base_cell,
    low_coverage): why an incomplete object gets no more tasks."""


class CommandOut(BaseModel):
    state: str


class MapGridOut(BaseModel):
    """The known part of the occupancy grid, compact enough to fetch every few seconds."""

    width: int
    height: int
    resolution: float
    """Metres per cell."""
    origin_x: float
    """World x of the lower-left corner of cell (0, 0)."""
    origin_y: float
    version: int
    """Grows with every scan fused; the live stream's ``map_version`` says when to fetch again."""
    cells: str
    """base64 of ``height * width`` uint8, row-major, row 0 at the lowest y: 0 unknown, 1 free, 2 occupied."""


class LiveTaskOut(BaseModel):
    id: str
    kind: str
    x: float
    y: float
    theta: float = 0.0
    route: list[tuple[float, float]] = []
    """Waypoints from the previous task (or the robot) to this one."""


class DoneTaskOut(BaseModel):
    id: str
    kind: str
    x: float
    y: float
    failed: bool = False


class LiveRobotOut(BaseModel):
    id: str
    x: float
    y: float
    theta: float
    mode: str
    state: str
    lost: bool
    path_revision: int
    tasks_done: int
    tasks_failed: int
    tasks_total: int
    queued: list[LiveTaskOut]
    """The task in progress first, then the ones waiting."""
    distance_m: float
    mode_switches: int
    trail_from: int
    """Index of the first trail point sent; 0 means the whole trail (replace, don't append)."""
    trail: list[tuple[float, float]]
    trail_len: int
    done: list[DoneTaskOut] = []
    """Finished tasks, sent once to a new client (later ones arrive as ``task_done`` events)."""


class MonitorSnapshotOut(BaseModel):
    """One frame of ``GET /events``: the mission now, plus what happened since the client's last frame."""

    seq: int
    """Number of the newest event sent (the SSE ``id``)."""
    mission_id: str
    state: str
    method: str
    sim_time_s: float
    started_at_s: float | None
    mission_time_s: float
    explored_fraction: float | None
    explored_m2: float
    """Known free floor area of the map."""
    map_version: int
    tasks_done: int
    tasks_total: int
    distance_m: float
    planning_rounds: int
    latency_ms_median: float | None
    messages_received: int
    messages_rejected: int
    end_reason: str | None
    robots: list[LiveRobotOut]
    modes: dict[str, list[tuple[float, str]]]
    """Per robot, (sim time, explorer | reconstructor | lost) at every change: the Gantt chart of modes."""
    events: list[dict[str, Any]]
    """Mission events (as in events.jsonl, plus ``seq``) after the client's last frame."""
