"""A fake ROS side for the ROS 2 driver: a Turtlebot-like robot in an empty rectangular room.

It stands in for rclpy, Nav2 and tf2 only: it follows navigation goals at the commanded speed (capped
by the speed limit), spins, aborts goals outside the room like a planner with no path would, and
publishes what the real topics carry, as the same plain data the real adapter produces: LaserScan
ranges (0 = no return, as the LDS does), a 16UC1 depth image with its CameraInfo ``k`` and the optical
frame's pose. ``Ros2Driver``'s own conversion code runs on it unchanged. Time passes in ``tick(dt)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .ros2_msgs import DepthImageData, LaserScanData, NavState, Pose


@dataclass
class FakeRoom:
    """An axis-aligned empty room: the walls, floor and ceiling are all the sensors see."""

    x_min: float = 0.0
    y_min: float = 0.0
    x_max: float = 6.0
    y_max: float = 4.0
    height: float = 2.5

    def inside(self, x: float, y: float, margin: float) -> bool:
        return self.x_min + margin <= x <= self.x_max - margin and self.y_min + margin <= y <= self.y_max - margin


@dataclass
class FakeRosAdapter:
    """Implements ``RosAdapter`` without ROS; inspect ``goals`` and ``velocity_limits`` in tests."""

    start: Pose = (1.0, 1.0, 0.0)
    room: FakeRoom = field(default_factory=FakeRoom)
    robot_radius: float = 0.22
    angular_speed: float = 1.5
    beams: int = 360
    lidar_range: tuple[float, float] = (0.12, 3.5)
    image_size: tuple[int, int] = (80, 60)  # (width, height)
    hfov_deg: float = 87.0
    camera_height: float = 0.2
    goals: list[list[Pose]] = field(default_factory=list)
    velocity_limits: list[float] = field(default_factory=list)
    closed: bool = False

    def __post_init__(self) -> None:
        self._pose = (float(self.start[0]), float(self.start[1]), float(self.start[2]))
        self._queue: list[Pose] = []
        self._spin_left = 0.0
        self._speed = 0.0
        self._state = NavState.IDLE
        self._limit = math.inf

    # ---------------------------------------------------------------- RosAdapter
    def wait_ready(self, timeout_s: float) -> None:
        return None

    def send_nav_goal(self, poses: Sequence[Pose], speed: float) -> None:
        self._check_open()
        self.goals.append([tuple(map(float, p)) for p in poses])  # type: ignore[misc]
        self._spin_left = 0.0
        if not poses or not all(self.room.inside(p[0], p[1], self.robot_radius) for p in poses):
            self._queue = []
            self._state = NavState.ABORTED  # the planner finds no path to a pose inside a wall
            return
        self._queue = [tuple(map(float, p)) for p in poses]  # type: ignore[misc]
        self._speed = float(speed)
        self._state = NavState.ACTIVE

    def spin(self, angle: float) -> None:
        self._check_open()
        self._queue = []
        self._spin_left = float(angle)
        self._state = NavState.ACTIVE

    def cancel(self) -> None:
        if self._state is NavState.ACTIVE:
            self._state = NavState.CANCELED
        self._queue = []
        self._spin_left = 0.0

    def nav_status(self) -> NavState:
        return self._state

    def latest_pose(self) -> Pose | None:
        return self._pose

    def set_velocity_limit(self, speed: float) -> None:
        self.velocity_limits.append(float(speed))
        self._limit = float(speed)

    def tick(self, dt: float) -> None:
        if self._state is not NavState.ACTIVE or dt <= 0:
            return
        if self._spin_left:
            turn = math.copysign(min(abs(self._spin_left), self.angular_speed * dt), self._spin_left)
            x, y, yaw = self._pose
            self._pose = (x, y, _wrap(yaw + turn))
            self._spin_left -= turn
            if abs(self._spin_left) < 1e-9:
                self._spin_left = 0.0
                self._state = NavState.SUCCEEDED
            return
        budget = min(self._speed, self._limit) * dt
        while self._queue and budget > 0:
            gx, gy, gyaw = self._queue[0]
            x, y, yaw = self._pose
            d = math.hypot(gx - x, gy - y)
            if d > 1e-9:
                step = min(d, budget)
                heading = math.atan2(gy - y, gx - x)
                self._pose = (x + step * math.cos(heading), y + step * math.sin(heading), heading)
                budget -= step
                if step < d:
                    return
            if len(self._queue) > 1:
                self._queue.pop(0)
                continue
            # at the last pose: turn to its heading (an angular budget for the rest of the step)
            x, y, yaw = self._pose
            err = _wrap(gyaw - yaw)
            turn = math.copysign(min(abs(err), self.angular_speed * dt), err)
            self._pose = (x, y, _wrap(yaw + turn))
            if abs(err) - abs(turn) < 1e-6:
                self._pose = (x, y, gyaw)
                self._queue = []
                self._state = NavState.SUCCEEDED
            return

    def latest_scan(self) -> LaserScanData | None:
        x, y, yaw = self._pose
        inc = 2.0 * math.pi / self.beams
        angles = np.arange(self.beams) * inc
        ranges = self._wall_distance(x, y, yaw + angles)
        lo, hi = self.lidar_range
        ranges = np.where((ranges >= lo) & (ranges <= hi), ranges, 0.0).astype(np.float32)
        return LaserScanData(angle_min=0.0, angle_increment=inc, range_min=lo, range_max=hi, ranges=ranges,
                             pose=self._pose)

    def latest_depth(self, sensor: str) -> DepthImageData | None:
        w, h = self.image_size
        fx = (w / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)
        cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
        x, y, yaw = self._pose
        forward = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
        down = np.array([0.0, 0.0, -1.0])
        pose = np.eye(4)
        pose[:3, 0], pose[:3, 1], pose[:3, 2] = right, down, forward
        pose[:3, 3] = (x, y, self.camera_height)
        u, v = np.meshgrid(np.arange(w), np.arange(h))
        rays = np.stack([(u - cx) / fx, (v - cy) / fx, np.ones_like(u, dtype=np.float64)], axis=-1)
        world = rays @ pose[:3, :3].T  # (h, w, 3); the camera-z component of each ray is 1
        depth = self._box_hit(pose[:3, 3], world)
        data = np.where(depth < 10.0, np.rint(depth * 1000.0), 0).astype(np.uint16)
        k = (fx, 0.0, cx, 0.0, fx, cy, 0.0, 0.0, 1.0)
        return DepthImageData(encoding="16UC1", data=data, k=k, world_from_camera=pose, robot_pose=self._pose)

    def close(self) -> None:
        self.closed = True

    # ---------------------------------------------------------------- geometry
    def _check_open(self) -> None:
        if self.closed:
            raise RuntimeError("FakeRosAdapter is closed")

    def _wall_distance(self, x: float, y: float, angles: np.ndarray) -> np.ndarray:
        c, s = np.cos(angles), np.sin(angles)
        r = self.room
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(c > 0, (r.x_max - x) / c, np.where(c < 0, (r.x_min - x) / c, np.inf))
            ty = np.where(s > 0, (r.y_max - y) / s, np.where(s < 0, (r.y_min - y) / s, np.inf))
        return np.minimum(tx, ty)

    def _box_hit(self, origin: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """Distance along each ray (in units of its length) to the room's walls, floor or ceiling."""
        r = self.room
        t = np.full(dirs.shape[:2], np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            for axis, lo, hi in ((0, r.x_min, r.x_max), (1, r.y_min, r.y_max), (2, 0.0, r.height)):
                d = dirs[..., axis]
                ta = np.where(d > 0, (hi - origin[axis]) / d, np.where(d < 0, (lo - origin[axis]) / d, np.inf))
                t = np.minimum(t, ta)
        return t


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi
