"""The ROS 2 / Nav2 driver: a Turtlebot3 (or any Nav2 robot with a lidar and a depth camera) as a ``Driver``.

Pure Python: everything ROS goes through a ``RosAdapter`` (``ros2_msgs.py``). This module converts
between the agent's world (waypoint arrays, ``LidarReading``, ``DepthReading``, modes) and ROS-shaped
data (Nav2 goals, LaserScan, 16UC1 depth + CameraInfo + TF), and keeps the few things a real robot does
not report itself: the mode profile, the switch timer and the distance travelled.

Choices for a body without an arm (a Turtlebot3):

* the reconstructor mode is a *profile* of the one head camera: a slower speed limit (Nav2's
  ``/speed_limit``) and a nearer depth range; ``scan_hand`` returns that near-range frame of the head
  camera, labelled ``"hand"`` so that the center fuses it as a reconstruction frame (its own hand range
  applies), and ignores the 5-DOF viewpoint: the base has already driven to the task's (x, y, theta);
* ``arm_reach()`` is 0 and ``head_tilts(n)`` is ``[0.0]``: a fixed camera has one view per stop;
* ``move_along`` sends the corners of the center's grid route (within ``route_tolerance_m``) as Nav2
  poses, oriented along the route, the last one at ``final_heading``; Nav2 plans between them.

``connect_ros2_driver`` is the only entry that needs rclpy; it imports ``ros2_adapter`` lazily.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence

import numpy as np

from protocol import Mode

from .base import DepthReading, LidarReading, MotionStatus
from .ros2_msgs import DepthImageData, LaserScanData, NavState, Pose, RosAdapter
from .ros2_params import Ros2Params

log = logging.getLogger(__name__)

_NAV_TO_MOTION = {
    NavState.IDLE: MotionStatus.IDLE,
    NavState.ACTIVE: MotionStatus.MOVING,
    NavState.SUCCEEDED: MotionStatus.ARRIVED,
    NavState.ABORTED: MotionStatus.BLOCKED,
    NavState.CANCELED: MotionStatus.IDLE,
}
_TELEPORT_M = 1.0
"""A pose jump larger than this between two steps is a relocalisation, not travel."""
_JITTER_M = 0.01
"""Pose changes below this are not added to the distance (localisation noise would inflate it)."""


class Ros2Error(RuntimeError):
    """The ROS side is missing something the driver needs (rclpy, a topic, a transform, Nav2)."""


# ---------------------------------------------------------------------------- conversions
def simplify_route(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Ramer-Douglas-Peucker: the fewest points whose polyline stays within ``tolerance`` of ``points``.

    A grid route from the center is a staircase of 5 cm steps; this keeps its corners and drops the rest.
    """
    n = len(points)
    if n <= 2:
        return points
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        seg = points[b] - points[a]
        rel = points[a + 1:b] - points[a]
        length = float(np.hypot(*seg))
        if length < 1e-12:
            dist = np.hypot(rel[:, 0], rel[:, 1])
        else:
            dist = np.abs(seg[0] * rel[:, 1] - seg[1] * rel[:, 0]) / length
        i = int(np.argmax(dist))
        if dist[i] > tolerance:
            keep[a + 1 + i] = True
            stack += [(a, a + 1 + i), (a + 1 + i, b)]
    return points[keep]


def route_to_poses(start: Pose, waypoints: np.ndarray, tolerance: float, final_heading: float | None) -> list[Pose]:
    """A grid route -> Nav2 goal poses: its corners (``simplify_route``), each facing along the route.

    The heading of a pose is the direction from the previous pose to it; the last pose gets
    ``final_heading`` when given (a viewpoint's orientation), else the last segment's direction.
    """
    wp = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
    if wp.shape[0] == 0:
        raise ValueError("move_along needs at least one waypoint")
    if not np.all(np.isfinite(wp)):
        raise ValueError("waypoints must be finite")
    anchor = np.array(start[:2], dtype=np.float64)
    kept = simplify_route(np.vstack([anchor, wp]), tolerance)[1:]
    if len(kept) == 0:  # every waypoint is where the robot stands
        kept = wp[-1:]
    poses: list[Pose] = []
    last = anchor
    yaw = float(start[2])
    for p in kept:
        if float(np.hypot(*(p - last))) > 1e-6:
            yaw = math.atan2(float(p[1] - last[1]), float(p[0] - last[0]))
        poses.append((float(p[0]), float(p[1]), yaw))
        last = p
    if final_heading is not None:
        x, y, _ = poses[-1]
        poses[-1] = (x, y, float(final_heading))
    return poses


def laser_scan_to_reading(scan: LaserScanData) -> LidarReading:
    """LaserScan -> LidarReading: beam angles from angle_min/increment, every non-return as inf."""
    ranges = np.asarray(scan.ranges, dtype=np.float32).ravel().copy()
    if ranges.size == 0:
        raise Ros2Error("LaserScan with no beams")
    if not (math.isfinite(scan.angle_increment) and scan.angle_increment != 0.0):
        raise Ros2Error(f"LaserScan with a bad angle_increment {scan.angle_increment!r}")
    angles = (scan.angle_min + np.arange(ranges.size, dtype=np.float64) * scan.angle_increment).astype(np.float32)
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(ranges) | (ranges < scan.range_min) | (ranges > scan.range_max) | (ranges <= 0)
    ranges[bad] = np.inf
    x, y, theta = (float(v) for v in scan.pose)
    return LidarReading(x, y, theta, angles, ranges, float(scan.range_max))


def depth_image_to_reading(image: DepthImageData, sensor: str, min_range: float, max_range: float,
                           depth_unit_m: float = 0.001) -> DepthReading:
    """A depth Image (+ CameraInfo, TF) -> DepthReading in uint16 mm, depth outside the profile dropped."""
    data = np.asarray(image.data)
    if data.ndim != 2 or data.size == 0:
        raise Ros2Error(f"depth image must be 2D, got shape {data.shape}")
    if image.encoding in ("16UC1", "mono16"):
        metres = data.astype(np.float64) * depth_unit_m
    elif image.encoding == "32FC1":
        metres = data.astype(np.float64)
    else:
        raise Ros2Error(f"unsupported depth encoding {image.encoding!r}: expected 16UC1 (mm) or 32FC1 (m)")
    with np.errstate(invalid="ignore"):
        keep = np.isfinite(metres) & (metres >= min_range) & (metres <= max_range)
    depth_mm = np.where(keep, np.rint(metres * 1000.0), 0).astype(np.uint16)
    if len(image.k) != 9:
        raise Ros2Error(f"CameraInfo.k must have 9 entries, got {len(image.k)}")
    fx, cx, fy, cy = (float(image.k[i]) for i in (0, 2, 4, 5))
    if not (fx > 0 and fy > 0):
        raise Ros2Error(f"CameraInfo has no focal length (k = {list(image.k)}): is the camera calibrated?")
    pose = np.asarray(image.world_from_camera, dtype=np.float64)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise Ros2Error("the camera's transform must be a finite 4x4 matrix")
    x, y, theta = (float(v) for v in image.robot_pose)
    return DepthReading(sensor=sensor, x=x, y=y, theta=theta, world_from_camera=pose, fx=fx, fy=fy, cx=cx,
                        cy=cy, depth_mm=depth_mm, min_range=float(min_range), max_range=float(max_range))


# ---------------------------------------------------------------------------- the driver
class Ros2Driver:
    """A ``Driver`` over a ``RosAdapter``: Nav2 moves the robot, the driver keeps the agent's view of it."""

    def __init__(self, adapter: RosAdapter, params: Ros2Params | None = None) -> None:
        self.adapter = adapter
        self.params = params or Ros2Params()
        self.robot_radius = self.params.robot_radius
        self._mode = Mode.EXPLORER
        self._switch_left = 0.0
        self._distance = 0.0
        self._anchor: Pose | None = adapter.latest_pose()
        self._last_pose: Pose | None = self._anchor
        self._closed = False
        adapter.set_velocity_limit(self.params.speed(self._mode))

    # ---------------------------------------------------------------- motion
    def pose(self) -> Pose:
        pose = self.adapter.latest_pose()
        if pose is None:
            if self._last_pose is None:
                raise Ros2Error(f"no pose yet: no transform {self.params.map_frame} -> {self.params.base_frame}")
            return self._last_pose
        self._last_pose = (float(pose[0]), float(pose[1]), float(pose[2]))
        return self._last_pose

    def move_along(self, waypoints: np.ndarray, speed: float, final_heading: float | None = None) -> None:
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be a positive number, got {speed!r}")
        poses = route_to_poses(self.pose(), waypoints, self.params.route_tolerance_m, final_heading)
        self.adapter.send_nav_goal(poses, float(speed))

    def rotate(self, angle: float) -> None:
        if not math.isfinite(angle):
            raise ValueError(f"angle must be finite, got {angle!r}")
        self.adapter.spin(float(angle))

    def stop(self) -> None:
        self.adapter.cancel()

    def motion_status(self) -> MotionStatus:
        status = _NAV_TO_MOTION[self.adapter.nav_status()]
        if self._switch_left > 0 and status is not MotionStatus.MOVING:
            return MotionStatus.SWITCHING
        return status

    def set_mode(self, mode: Mode) -> float:
        """Apply a mode's profile (speed limit, depth range); returns the seconds the switch takes."""
        mode = Mode(mode)
        if mode is self._mode:
            return 0.0
        self._mode = mode
        self.adapter.set_velocity_limit(self.params.speed(mode))
        self._switch_left = self.params.mode_switch_s
        return self.params.mode_switch_s

    def speed(self, mode: Mode) -> float:
        return self.params.speed(str(Mode(mode)))

    def distance_travelled(self) -> float:
        return self._distance

    def advance(self, dt: float) -> None:
        """The robot moves by itself: let the adapter work, count the switch down, integrate the odometry."""
        self.adapter.tick(dt)
        self._switch_left = max(0.0, self._switch_left - max(0.0, dt))
        pose = self.adapter.latest_pose()
        if pose is None:
            return
        if self._anchor is None:
            self._anchor = pose
            return
        step = math.hypot(pose[0] - self._anchor[0], pose[1] - self._anchor[1])
        if step >= _JITTER_M:
            if step < _TELEPORT_M:
                self._distance += step
            else:
                log.warning("pose jumped %.2f m (relocalised?); not counted as travel", step)
            self._anchor = pose

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self.adapter.cancel()
        finally:
            self.adapter.close()

    # ---------------------------------------------------------------- sensors
    def scan_lidar(self) -> LidarReading:
        scan = self.adapter.latest_scan()
        if scan is None:
            raise Ros2Error(f"no LaserScan received on {self.params.scan_topic}")
        return laser_scan_to_reading(scan)

    def scan_depth(self, sensor: str, tilt: float = 0.0) -> DepthReading:
        """A frame of the fixed camera; ``tilt`` is ignored. ``"hand"`` = the reconstructor's near profile."""
        if sensor == "head":
            lo, hi = self.params.depth_range(Mode.EXPLORER)
        elif sensor == "hand":
            lo, hi = self.params.depth_range(Mode.RECONSTRUCTOR)
        else:
            raise ValueError(f"unknown sensor {sensor!r}: use 'head' or 'hand'")
        image = self.adapter.latest_depth("head")
        if image is None:
            raise Ros2Error(f"no depth image received on {self.params.depth_topic}")
        return depth_image_to_reading(image, sensor, lo, hi, self.params.depth_unit_m)

    def scan_hand(self, viewpoint: tuple[float, float, float, float, float]) -> DepthReading:
        """No arm: the head camera's near-range frame from where the base stands (see the module doc)."""
        if len(tuple(viewpoint)) != 5:
            raise ValueError("viewpoint must be (x, y, z, theta, phi)")
        return self.scan_depth("hand")

    def arm_reach(self) -> float:
        return 0.0

    def head_tilts(self, count: int) -> list[float]:
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ValueError(f"count must be a positive int, got {count!r}")
        return [0.0]


def connect_ros2_driver(robot_id: str, params: Ros2Params | None = None,
                        node_args: Sequence[str] = ()) -> Ros2Driver:
    """Start rclpy, wait for the robot to be ready, return the driver. Needs a sourced ROS 2."""
    params = params or Ros2Params()
    try:
        from .ros2_adapter import RclpyAdapter
    except ImportError as exc:
        raise Ros2Error(
            f"the ros2 driver needs rclpy, Nav2 (nav2_msgs) and tf2_ros ({exc.name or exc} not importable): "
            "source ROS 2 first, e.g. `source /opt/ros/jazzy/setup.bash`, in a Python that matches it"
        ) from None
    adapter = RclpyAdapter(robot_id, params, node_args)
    try:
        adapter.wait_ready(params.ready_timeout_s)
    except BaseException:
        adapter.close()
        raise
    return Ros2Driver(adapter, params)
