"""Every message on the wire, as pydantic v2 models.

Each message has a ``type`` tag (so one decoder can tell them apart) and a protocol version ``v``.
Floats that describe the physical world must be finite: a NaN pose is refused at the boundary, not
discovered later inside a planner.
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import Annotated, Literal

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

from .arrays import ArrayField
from .keys import ID_PATTERN
from .version import PROTOCOL_VERSION

MAX_LIDAR_BEAMS = 8192
"""Beams in one planar scan (a 0.05 degree, 360 degree lidar has 7200)."""
MAX_INSTANCE_ID = 32767
"""Largest instance id in a depth frame's mask: the center keeps instance labels in 15 bits."""
ROUTE_START_TOLERANCE_M = 0.3
"""A task's route whose first waypoint is farther than this from the robot does not start where it stands:
the agent holds it for a reroute and the center sends routes from where the robot is."""

RobotId = Annotated[str, Field(pattern=f"^{ID_PATTERN}$")]
MissionId = Annotated[str, Field(pattern=f"^{ID_PATTERN}$")]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
TaskId = Annotated[str, Field(min_length=1, max_length=64)]
NonNegFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
SimTime = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]


def _finite_matrix(m: list[list[float]]) -> list[list[float]]:
    if len(m) != 4 or any(len(row) != 4 for row in m):
        raise ValueError("camera pose must be a 4x4 matrix")
    if not all(math.isfinite(v) for row in m for v in row):
        raise ValueError("camera pose must be finite")
    return m


class Mode(StrEnum):
    """Scanning mode of a robot (paper section 3): fast/far/wide or slow/near/narrow."""

    EXPLORER = "explorer"
    RECONSTRUCTOR = "reconstructor"


class TaskKind(StrEnum):
    TURNAROUND = "turnaround"
    EXPLORATION = "exploration"
    RECONSTRUCTION = "reconstruction"

    @property
    def mode(self) -> Mode:
        return Mode.RECONSTRUCTOR if self is TaskKind.RECONSTRUCTION else Mode.EXPLORER


class RobotState(StrEnum):
    STARTING = "starting"
    IDLE = "idle"
    MOVING = "moving"
    SCANNING = "scanning"
    SWITCHING = "switching"
    STOPPED = "stopped"


class WireModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)


class Message(WireModel):
    v: int = PROTOCOL_VERSION


class Pose2D(WireModel):
    x: FiniteFloat
    y: FiniteFloat
    theta: FiniteFloat


class Task(WireModel):
    """One viewpoint to visit and scan. ``route`` leads from the previous task (or the robot) to it.

    (x, y, theta) is where the robot base goes. A reconstruction task also names the 5-DOF camera
    ``viewpoint`` (x, y, z, theta, phi) the arm holds the hand camera at, and the surface point
    ``target`` (x, y, z) it looks at.
    """

    id: Annotated[str, Field(min_length=1, max_length=64)]
    kind: TaskKind
    x: FiniteFloat
    y: FiniteFloat
    theta: FiniteFloat
    z: FiniteFloat | None = None
    phi: FiniteFloat | None = None
    target_instance: int | None = None
    viewpoint: tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat] | None = None
    target: tuple[FiniteFloat, FiniteFloat, FiniteFloat] | None = None
    views: list[tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]] | None = \
        Field(default=None, min_length=1, max_length=16)
    """A reconstruction task's hand-camera views (x, y, z, theta, phi), ``viewpoint`` first: the overlapping
    frames the arm takes from the base pose, each checked by the center like the viewpoint (not in a wall
    or the object, sight line clear, within the arm's reach). Required on a reconstruction task, refused on
    any other: the agent takes exactly these frames and plans none of its own."""
    route: list[tuple[FiniteFloat, FiniteFloat]] = Field(default_factory=list, max_length=20_000)
    mode: Mode | None = None
    """The mode to run it in; None = the kind's own (exploration: explorer, reconstruction: reconstructor).
    Set by methods that freeze modes, e.g. NoEx runs exploration tasks with reconstructor properties."""
    transit_m: NonNegFloat | None = None
    """Drive the first ``transit_m`` metres of ``route`` in explorer mode (arm tucked, explorer speed), then
    switch to the task's mode for the rest: a far reconstruction viewpoint is reached fast. None: the
    whole route in the task's mode."""
    theta_tolerance: Annotated[float, Field(ge=0.0, le=math.pi, allow_inf_nan=False)] | None = None
    """Radians either side of ``theta`` the base may end at: an exploration view's camera still frames all
    the frontier it is meant to observe anywhere in that range, so the robot turns only as far as the
    range's near edge (in-place turns are a third of a robot's standing time). None: exactly ``theta``."""

    @model_validator(mode="after")
    def _camera_fields_match_kind(self) -> Task:
        """A reconstruction task is the arm's frames at one base pose: without its viewpoint, target and
        views an agent could only guess them (unchecked against the center's map); another kind's views
        would never be taken."""
        if self.kind is TaskKind.RECONSTRUCTION:
            if self.viewpoint is None or self.target is None or self.views is None:
                missing = [name for name in ("viewpoint", "target", "views") if getattr(self, name) is None]
                raise ValueError(f"reconstruction task {self.id!r} names no {', '.join(missing)}")
            if tuple(self.views[0]) != tuple(self.viewpoint):
                raise ValueError(f"reconstruction task {self.id!r}: its first view is not its viewpoint")
        elif self.views is not None:
            raise ValueError(f"{self.kind} task {self.id!r} names views: only a reconstruction task has them")
        return self

    @property
    def run_mode(self) -> Mode:
        return self.mode if self.mode is not None else self.kind.mode


class TaskPath(Message):
    """A robot's whole current task path. Revisions only grow; tasks already given never change order."""

    type: Literal["task_path"] = "task_path"
    mission_id: MissionId
    robot_id: RobotId
    revision: Annotated[int, Field(ge=0)]
    tasks: list[Task] = Field(max_length=5_000)
    sim_time: SimTime = 0.0
    finished: Annotated[int, Field(ge=0)] = 0
    """Tasks at the head of the path the center already counts as finished: an agent that restarted (and
    forgot what it did) skips them instead of doing them twice."""
    offset: Annotated[int, Field(ge=0)] = 0
    """Tasks at the head of the whole path left out of ``tasks`` (all of them finished): a long mission's
    path is sent from near its first unfinished task, so that it stays within ``tasks``' bound. Indices
    (``finished`` here, ``RobotStatus.task_index``) count from the head of the whole path."""

    @model_validator(mode="after")
    def _offset_within_finished(self) -> TaskPath:
        if self.offset > self.finished:
            raise ValueError(f"offset {self.offset} leaves out tasks that are not finished ({self.finished})")
        return self


class RobotStatus(Message):
    """Heartbeat of a robot: sent at a fixed rate and at every task end."""

    type: Literal["status"] = "status"
    mission_id: MissionId
    robot_id: RobotId
    seq: Annotated[int, Field(ge=0)]
    sim_time: SimTime
    pose: Pose2D
    mode: Mode
    state: RobotState
    path_revision: Annotated[int, Field(ge=-1)] = -1
    task_index: Annotated[int, Field(ge=0)] = 0
    """Number of tasks of the current path that are finished (done or failed), in path order."""
    failed_task_ids: list[TaskId] = Field(default_factory=list, max_length=256)
    distance_m: NonNegFloat = 0.0
    busy_s: NonNegFloat = 0.0
    idle_s: NonNegFloat = 0.0
    mode_switches: Annotated[int, Field(ge=0)] = 0
    battery: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    scans_taken: Annotated[int, Field(ge=0)] = 0
    """Sequence number of the robot's latest scan (0: none yet). A center holding every scan up to it knows
    nothing of this robot is still in flight (it may then end the mission without waiting out a quiet
    period)."""


class LidarScan(Message):
    """A planar range scan taken at ``pose`` (angles in the robot frame, inf = no return)."""

    type: Literal["lidar"] = "lidar"
    mission_id: MissionId
    robot_id: RobotId
    seq: Annotated[int, Field(ge=0)]
    sim_time: SimTime
    pose: Pose2D
    angles: ArrayField("float32", 1)
    ranges: ArrayField("float32", 1)
    max_range: Annotated[float, Field(gt=0.0, le=100.0)]

    @model_validator(mode="after")
    def _same_length(self) -> LidarScan:
        if self.angles.shape != self.ranges.shape:
            raise ValueError(f"angles {self.angles.shape} and ranges {self.ranges.shape} differ")
        if self.angles.size > MAX_LIDAR_BEAMS:
            raise ValueError(f"{self.angles.size} beams exceed {MAX_LIDAR_BEAMS}")
        if not np.isfinite(self.angles).all():  # an inf angle has no direction: the ray cast fails
            raise ValueError("beam angles must be finite")
        return self


class Intrinsics(WireModel):
    fx: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    fy: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    cx: FiniteFloat
    cy: FiniteFloat
    width: Annotated[int, Field(gt=0, le=4096)]
    height: Annotated[int, Field(gt=0, le=4096)]


class DepthFrame(Message):
    """One depth image (uint16, ``depth_unit`` metres per count, 0 = no return) with its camera pose."""

    type: Literal["depth"] = "depth"
    mission_id: MissionId
    robot_id: RobotId
    seq: Annotated[int, Field(ge=0)]
    sim_time: SimTime
    sensor: Literal["head", "hand"]
    pose: Pose2D
    camera_pose: Annotated[list[list[float]], AfterValidator(_finite_matrix)]
    """world_from_camera, OpenCV convention (x right, y down, z forward)."""
    intrinsics: Intrinsics
    depth: ArrayField("uint16", 2)
    depth_unit: Annotated[float, Field(gt=0.0, le=1.0)] = 0.001
    min_range: NonNegFloat = 0.0
    max_range: Annotated[float, Field(gt=0.0, le=100.0)] = 5.0
    instance: ArrayField("int32", 2) | None = None
    """Per-pixel instance ids from the robot's segmenter (-1 none, 0 structure, >= 1 objects)."""
    instance_categories: dict[int, Annotated[str, Field(max_length=64)]] | None = Field(default=None, max_length=1024)
    """Category of each instance id present in ``instance`` (what Mask R-CNN's class head gives)."""
    task_id: TaskId | None = None

    @model_validator(mode="after")
    def _shapes_match(self) -> DepthFrame:
        want = (self.intrinsics.height, self.intrinsics.width)
        if self.depth.shape != want:
            raise ValueError(f"depth shape {self.depth.shape} does not match intrinsics {want}")
        if self.instance is not None:
            if self.instance.shape != want:
                raise ValueError(f"instance shape {self.instance.shape} does not match depth {want}")
            if self.instance.size and not (-1 <= self.instance.min() and self.instance.max() <= MAX_INSTANCE_ID):
                raise ValueError(f"instance ids must be in [-1, {MAX_INSTANCE_ID}]")
        return self


class RobotSummary(WireModel):
    id: RobotId
    path_revision: int
    tasks_total: int
    tasks_done: int
    lost: bool = False
    scan_seq: int = -1
    """The center has accepted (and stored) every scan of this robot up to this sequence number: the
    agent's acknowledgement; it re-sends what it kept above it (the center drops duplicates)."""
    scan_seq_max: int = -1
    """Highest scan sequence number accepted, gaps below it or not: where a restarted agent that lost its
    buffer numbers on from."""


class MissionSummary(Message):
    """What the center's state queryable answers, for agents that (re)join."""

    type: Literal["mission_summary"] = "mission_summary"
    mission_id: MissionId
    state: str
    sim_time: SimTime
    robots: list[RobotSummary] = Field(default_factory=list)


Scan = Annotated[LidarScan | DepthFrame, Field(discriminator="type")]
AnyMessage = Annotated[
    TaskPath | RobotStatus | LidarScan | DepthFrame | MissionSummary, Field(discriminator="type")
]
