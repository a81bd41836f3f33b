"""The ``Driver`` protocol: everything the agent may ask of a robot body, simulated or real.

The agent never sees the body itself. A driver is non-blocking: ``move_along`` and ``rotate`` start a
motion, ``motion_status`` reports on it, and ``advance`` lets simulated time pass (a real driver's body
moves by itself, so its ``advance`` only polls).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import numpy as np

from protocol import Mode


class MotionStatus(StrEnum):
    IDLE = "idle"
    MOVING = "moving"
    ARRIVED = "arrived"
    BLOCKED = "blocked"
    SWITCHING = "switching"


@dataclass(frozen=True)
class LidarReading:
    x: float
    y: float
    theta: float
    angles: np.ndarray  # float32, robot frame
    ranges: np.ndarray  # float32, inf = no return
    max_range: float


@dataclass(frozen=True)
class DepthReading:
    sensor: str  # "head" | "hand"
    x: float
    y: float
    theta: float
    world_from_camera: np.ndarray  # (4,4), OpenCV camera convention
    fx: float
    fy: float
    cx: float
    cy: float
    depth_mm: np.ndarray  # (H,W) uint16, 0 = no return
    min_range: float
    max_range: float
    instance: np.ndarray | None = None  # (H,W) int32 segmentation, if the robot has one
    instance_categories: dict[int, str] | None = None  # category of each instance id in ``instance``


class Driver(Protocol):
    """What an agent needs from a robot body."""

    robot_radius: float

    def pose(self) -> tuple[float, float, float]: ...
    def move_along(self, waypoints: np.ndarray, speed: float, final_heading: float | None = None) -> None: ...
    def rotate(self, angle: float) -> None: ...
    def stop(self) -> None: ...
    def motion_status(self) -> MotionStatus: ...
    def set_mode(self, mode: Mode) -> float: ...
    def speed(self, mode: Mode) -> float: ...
    def scan_lidar(self) -> LidarReading: ...
    def scan_depth(self, sensor: str, tilt: float = 0.0) -> DepthReading: ...
    def scan_hand(self, viewpoint: tuple[float, float, float, float, float]) -> DepthReading: ...
    """Hand-camera frame with the arm holding the camera at a 5-DOF viewpoint (x, y, z, theta, phi)."""
    def arm_reach(self) -> float: ...
    def head_tilts(self, count: int) -> list[float]: ...
    def distance_travelled(self) -> float: ...
    def advance(self, dt: float) -> None: ...
    def close(self) -> None: ...
