"""Settings of the ROS 2 / Nav2 driver: topics, frames, the two mode profiles, from the ``[ros2]`` table.

Defaults fit a Turtlebot3 Waffle (Pi) with a RealSense D435 on top and Nav2's standard bringup: the
robot has one fixed depth camera and no arm, so the two modes of the paper become two *profiles* of the
same camera and base: explorer = full speed and the camera's far range; reconstructor = a slower speed
limit and a near range (closer, denser frames of an object).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from ..params import check_fields, from_table

NAV_ACTIONS = ("navigate_through_poses", "navigate_to_pose")


@dataclass(frozen=True)
class Ros2Params:
    map_frame: str = "map"
    """The fixed frame of Nav2's goals and of every pose the driver reports."""
    base_frame: str = "base_footprint"
    """The robot's base frame (TF ``map -> base_frame`` is the pose)."""
    scan_topic: str = "/scan"
    """``sensor_msgs/LaserScan`` of the 2D lidar (the Turtlebot3's LDS)."""
    depth_topic: str = "/camera/camera/depth/image_rect_raw"
    """``sensor_msgs/Image`` 16UC1 (mm) or 32FC1 (m) depth; realsense-ros 4.x publishes it here."""
    camera_info_topic: str = "/camera/camera/depth/camera_info"
    """``sensor_msgs/CameraInfo`` of that depth image (its ``k`` matrix is used)."""
    camera_frame: str = ""
    """Optical frame of the depth image; empty = the image header's ``frame_id``."""
    nav_action: str = "navigate_through_poses"
    """``navigate_through_poses`` (one goal for the whole route) or ``navigate_to_pose`` (one per waypoint)."""
    spin_action: str = "spin"
    """Nav2's Spin behaviour (the in-place turn-around)."""
    speed_limit_topic: str = "/speed_limit"
    """``nav2_msgs/SpeedLimit`` topic of the controller server (the mode's speed profile)."""
    robot_radius: float = 0.22
    """Footprint radius in metres (Waffle: 0.22; Burger: 0.105)."""
    explorer_speed: float = 0.22
    """m/s; the Waffle's limit is 0.26."""
    reconstructor_speed: float = 0.1
    explorer_min_range: float = 0.3
    explorer_max_range: float = 3.0
    """Depth beyond this is dropped in explorer mode (D435 noise grows with the square of the range)."""
    reconstructor_min_range: float = 0.2
    reconstructor_max_range: float = 1.2
    mode_switch_s: float = 1.0
    """Time to apply a profile (speed limit, camera range) before moving on; no arm to (un)tuck."""
    route_tolerance_m: float = 0.1
    """The center's grid routes are thinned to the corners of a polyline within this distance of them."""
    ready_timeout_s: float = 60.0
    """How long start-up waits for TF, the first scan and depth frame, and Nav2's action servers."""
    depth_unit_m: float = 0.001
    """Metres per unit of a 16UC1 depth image (REP 118: millimetres)."""

    def __post_init__(self) -> None:
        check_fields(self)
        for name in ("map_frame", "base_frame", "scan_topic", "depth_topic", "camera_info_topic",
                     "spin_action", "speed_limit_topic"):
            if not getattr(self, name):
                raise ValueError(f"Ros2Params.{name} must not be empty")
        if self.nav_action not in NAV_ACTIONS:
            raise ValueError(f"Ros2Params.nav_action must be one of {NAV_ACTIONS}, got {self.nav_action!r}")
        if self.explorer_min_range >= self.explorer_max_range:
            raise ValueError("Ros2Params: explorer_min_range must be below explorer_max_range")
        if self.reconstructor_min_range >= self.reconstructor_max_range:
            raise ValueError("Ros2Params: reconstructor_min_range must be below reconstructor_max_range")

    def speed(self, mode: str) -> float:
        """The speed limit of a mode profile."""
        return self.reconstructor_speed if str(mode) == "reconstructor" else self.explorer_speed

    def depth_range(self, mode: str) -> tuple[float, float]:
        """(min, max) depth kept in a mode profile, metres."""
        if str(mode) == "reconstructor":
            return self.reconstructor_min_range, self.reconstructor_max_range
        return self.explorer_min_range, self.explorer_max_range

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Ros2Params:
        return from_table(cls, data, "ros2")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)
