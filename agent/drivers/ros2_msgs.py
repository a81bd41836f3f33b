"""The ROS side of the ROS 2 driver, as plain Python: ROS-shaped data and the ``RosAdapter`` protocol.

``Ros2Driver`` (``ros2.py``) depends only on this module, never on rclpy: the real adapter
(``ros2_adapter.py``, the one module that imports rclpy, Nav2's messages and tf2) turns ROS messages
into these dataclasses, and the fake adapter of the tests (``ros2_fake.py``) produces the same shapes
from a simulated robot. So the driver's conversion code is what both run.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import numpy as np

Pose = tuple[float, float, float]
"""(x, y, yaw) in the map frame, metres and radians."""


class NavState(StrEnum):
    """The state of the last navigation (or spin) goal, after ``action_msgs/GoalStatus``."""

    IDLE = "idle"  # no goal sent yet
    ACTIVE = "active"  # sent, accepted or executing
    SUCCEEDED = "succeeded"
    ABORTED = "aborted"  # Nav2 gave up (no path, stuck, timed out) or rejected the goal
    CANCELED = "canceled"


@dataclass(frozen=True)
class LaserScanData:
    """A ``sensor_msgs/LaserScan`` and the pose of its frame in the map at the scan's stamp."""

    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: np.ndarray  # float32; 0, NaN, inf or out of [range_min, range_max] = no return
    pose: Pose
    stamp: float = 0.0


@dataclass(frozen=True)
class DepthImageData:
    """A ``sensor_msgs/Image`` of depth with its ``CameraInfo`` and TF at the image's stamp."""

    encoding: str  # "16UC1" (REP 118: mm) or "32FC1" (m)
    data: np.ndarray  # (H, W) uint16 or float32
    k: tuple[float, ...]  # CameraInfo.k, row-major 3x3
    world_from_camera: np.ndarray  # (4, 4): map <- optical frame (z forward, x right, y down)
    robot_pose: Pose
    stamp: float = 0.0


class RosAdapter(Protocol):
    """What the ROS 2 driver asks of the ROS side.

    ``send_nav_goal`` and ``spin`` must report ``NavState.ACTIVE`` from ``nav_status`` as soon as they
    return (before the action server has even answered), so that the agent never mistakes the previous
    goal's outcome for this one's.
    """

    def wait_ready(self, timeout_s: float) -> None:
        """Block until a pose, a scan, a depth frame and the Nav2 action servers are there; raise if not."""
        ...

    def send_nav_goal(self, poses: Sequence[Pose], speed: float) -> None: ...
    def spin(self, angle: float) -> None: ...
    def cancel(self) -> None: ...
    def nav_status(self) -> NavState: ...
    def latest_pose(self) -> Pose | None: ...
    def latest_scan(self) -> LaserScanData | None: ...
    def latest_depth(self, sensor: str) -> DepthImageData | None: ...
    def set_velocity_limit(self, speed: float) -> None: ...

    def tick(self, dt: float) -> None:
        """Called at every agent step with the elapsed time (a real adapter has its own executor thread)."""
        ...

    def close(self) -> None: ...
