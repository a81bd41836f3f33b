"""The simulated driver: a ``DiffDriveBody`` and Open3D-rendered sensors inside a scene.

Everything simulator-specific stays behind the ``Driver`` protocol: the agent cannot tell this body from
a real one, except that time passes only when ``advance`` is called.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from protocol import Mode
from sim_agents.body import DiffDriveBody
from sim_agents.params import SimParams
from sim_agents.scenes import Scene
from sim_agents.sensors import (
    depth_to_uint16_mm,
    hand_camera_pose,
    head_camera_pose,
    render_depth,
    scan_lidar,
    tilt_sweep_angles,
)

from .base import DepthReading, LidarReading, MotionStatus

OtherBodies = Callable[[], np.ndarray]
"""Returns (k, 3) rows (x, y, radius) of the other robots' bodies, so the sensors see them, or (k, 4) rows
with each one's place in the roster (``priority``, lower comes first) as well, which solid bodies
(``BodySpec.robot_contacts``) need to know who gives way."""


class SimDriver:
    def __init__(
        self,
        scene: Scene,
        start_pose: tuple[float, float, float],
        params: SimParams | None = None,
        seed: int = 0,
        other_bodies: OtherBodies | None = None,
        priority: int = 0,
    ) -> None:
        self.params = params or SimParams()
        self.scene = scene
        self.robot_radius = self.params.body.radius
        self._rc = scene.raycasting_scene()
        self._tri_instance = scene.triangle_instance
        grid = scene.ground_truth(resolution=0.05, robot_height=self.params.body.height,
                                  robot_radius=self.params.body.radius)
        x, y, theta = (float(v) for v in start_pose)
        if not bool(grid.is_collision_free(np.array([[x, y]]))[0]):
            raise ValueError(f"start pose ({x:.2f}, {y:.2f}) is not collision free in scene {scene.name}")
        self.other_bodies = other_bodies
        self.priority = int(priority)
        solid = self.params.body.robot_contacts and other_bodies is not None
        self.body = DiffDriveBody(self.params.body, grid.is_collision_free, pose=(x, y, theta),
                                  others=self._solid_bodies if solid else None)
        self.rng = np.random.default_rng(seed)
        self.camera_in_solid_frames = 0
        """Depth frames taken with the camera inside a solid (the arm asked to reach into furniture):
        they come back empty, as a real camera there would measure nothing (see ``render_depth``)."""
        self._categories = {int(o.instance_id): o.category for o in scene.objects}

    def _solid_bodies(self) -> np.ndarray:
        """The other bodies with the patience this one has for each: ``robot_wait_s``, twice that for a
        robot later in the roster (it gives way first)."""
        assert self.other_bodies is not None
        rows = np.asarray(self.other_bodies(), dtype=np.float64)
        if rows.size == 0:
            return np.zeros((0, 4))
        rows = rows.reshape(len(rows), -1)
        wait = self.params.body.robot_wait_s
        later = rows[:, 3] > self.priority if rows.shape[1] > 3 else np.zeros(len(rows), dtype=bool)
        return np.column_stack([rows[:, :3], np.where(later, 2.0 * wait, wait)])

    # ---------------------------------------------------------------- motion
    def pose(self) -> tuple[float, float, float]:
        return self.body.pose

    def move_along(self, waypoints: np.ndarray, speed: float, final_heading: float | None = None) -> None:
        self.body.follow(np.asarray(waypoints, dtype=np.float64).reshape(-1, 2), speed, final_heading)

    def rotate(self, angle: float) -> None:
        if abs(abs(angle) - 2 * math.pi) < 1e-9:
            self.body.turn_around()
        else:
            self.body.rotate_to(self.body.pose[2] + angle)

    def stop(self) -> None:
        self.body.stop()

    def motion_status(self) -> MotionStatus:
        if self.body.switching_remaining_s > 0:
            return MotionStatus.MOVING if self.body.motion_queued else MotionStatus.SWITCHING
        if self.body.busy:
            return MotionStatus.MOVING
        if self.body.last_outcome == "blocked":
            return MotionStatus.BLOCKED
        if self.body.last_outcome == "arrived":
            return MotionStatus.ARRIVED
        return MotionStatus.IDLE

    def set_mode(self, mode: Mode) -> float:
        return self.body.set_mode(str(mode))  # type: ignore[arg-type]

    def speed(self, mode: Mode) -> float:
        return self.params.body.speed_for_mode(str(mode))

    def distance_travelled(self) -> float:
        return self.body.distance_travelled

    def advance(self, dt: float) -> None:
        self.body.advance(dt)

    def close(self) -> None:
        pass

    # ---------------------------------------------------------------- sensors
    def scan_lidar(self) -> LidarReading:
        x, y, theta = self.body.pose
        spec = self.params.lidar
        r = scan_lidar(self._rc, spec, x, y, theta, rng=self.rng)
        ranges = r.ranges
        if self.other_bodies is not None:
            bodies = np.asarray(self.other_bodies(), dtype=np.float64)
            bodies = bodies.reshape(len(bodies), -1)[:, :3] if bodies.size else np.zeros((0, 3))
            ranges = _occlude_lidar(ranges, r.angles, x, y, theta, bodies, spec.max_range)
        return LidarReading(x, y, theta, r.angles, ranges.astype(np.float32), spec.max_range)

    def head_tilts(self, count: int) -> list[float]:
        return [float(a) for a in tilt_sweep_angles(self.params.body, count)]

    def arm_reach(self) -> float:
        return self.params.body.arm_reach_m

    def scan_hand(self, viewpoint: tuple[float, float, float, float, float]) -> DepthReading:
        """The arm holds the hand camera at ``viewpoint``, clamped to its reach and height range."""
        bx, by, btheta = self.body.pose
        x, y, z, theta, phi = (float(v) for v in viewpoint)
        body = self.params.body
        d = math.hypot(x - bx, y - by)
        if d > body.arm_reach_m:
            x = bx + (x - bx) * body.arm_reach_m / d
            y = by + (y - by) * body.arm_reach_m / d
        z = min(max(z, body.arm_min_height), body.arm_max_height)
        phi = float(np.clip(phi, -math.pi / 2, math.pi / 2))
        spec = self.params.hand_camera
        pose = hand_camera_pose(x, y, z, theta, phi)
        return self._reading("hand", spec, pose, bx, by, btheta)

    def scan_depth(self, sensor: str, tilt: float = 0.0) -> DepthReading:
        if sensor not in ("head", "hand"):
            raise ValueError(f"unknown sensor {sensor!r}: use 'head' or 'hand'")
        x, y, theta = self.body.pose
        if sensor == "hand":
            spec = self.params.hand_camera
            z = min(max(self.params.body.head_camera_height * 0.8, self.params.body.arm_min_height),
                    self.params.body.arm_max_height)
            pose = hand_camera_pose(x, y, z, theta, float(np.clip(tilt, -math.pi / 2, math.pi / 2)))
        else:
            spec = self.params.head_camera
            pose = head_camera_pose(x, y, theta, tilt, self.params.body)
        return self._reading(sensor, spec, pose, x, y, theta)

    def _reading(self, sensor: str, spec: Any, pose: np.ndarray, x: float, y: float, theta: float) -> DepthReading:
        noise = self.params.noise if self.params.noise.enabled else None
        render = render_depth(self._rc, self._tri_instance, spec, pose, rng=self.rng, noise=noise)
        if render.in_solid:
            self.camera_in_solid_frames += 1
        fx, fy, cx, cy = spec.intrinsics()
        ids = np.unique(render.instance)
        categories = {int(i): self._categories[int(i)] for i in ids if int(i) in self._categories}
        return DepthReading(
            sensor=sensor, x=x, y=y, theta=theta, world_from_camera=render.world_from_camera,
            fx=fx, fy=fy, cx=cx, cy=cy, depth_mm=depth_to_uint16_mm(render.depth_m, spec.depth_unit_m),
            min_range=spec.min_range_m, max_range=spec.max_range_m, instance=render.instance,
            instance_categories=categories,
        )


def _occlude_lidar(ranges: np.ndarray, angles: np.ndarray, x: float, y: float, theta: float,
                   bodies: np.ndarray, max_range: float) -> np.ndarray:
    """Other robots are discs the lidar sees (ray-circle intersection, vectorised over beams x bodies)."""
    bodies = np.asarray(bodies, dtype=np.float64).reshape(-1, 3)
    if bodies.size == 0:
        return ranges
    d = np.stack([np.cos(angles + theta), np.sin(angles + theta)], axis=1)  # (n, 2)
    oc = np.array([x, y])[None, :] - bodies[:, :2]  # (k, 2)
    b = d @ oc.T  # (n, k)
    c = (oc**2).sum(axis=1)[None, :] - bodies[None, :, 2] ** 2
    disc = b * b - c
    t = -b - np.sqrt(np.where(disc >= 0, disc, np.nan))
    t = np.where((disc >= 0) & (t > 0) & (c > 0), t, np.inf)
    hit = t.min(axis=1)
    out = np.minimum(ranges, np.where(hit <= max_range, hit, np.inf))
    return out.astype(np.float32)
