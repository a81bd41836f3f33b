"""The real ROS side of the ROS 2 driver: rclpy, Nav2's actions, tf2. The only module importing them.

Imported only when ``asyncscan agent --driver ros2`` runs (by ``ros2.connect_ros2_driver``), in a
Python that has ROS 2 sourced (Humble or Jazzy; rclpy must match the interpreter's version).

What it does with the ROS graph:

* goals: ``nav2_msgs/action/NavigateThroughPoses`` (one goal for the whole route) or
  ``NavigateToPose`` (one waypoint after the other), and ``Spin`` for the turn-around;
* speed: ``nav2_msgs/msg/SpeedLimit`` on ``/speed_limit`` (absolute, m/s) for the mode's profile;
* pose: TF ``map -> base_footprint`` (AMCL or SLAM publishes ``map -> odom``);
* lidar: ``sensor_msgs/LaserScan`` with the pose of its frame at the scan's stamp;
* depth: ``sensor_msgs/Image`` (16UC1 or 32FC1) + ``CameraInfo``, the optical frame's pose from TF.

Callbacks only convert and store the latest message (no blocking work there); a
``MultiThreadedExecutor`` spins the node in a background thread.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import rclpy
from action_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseStamped
from nav2_msgs.action import NavigateThroughPoses, NavigateToPose, Spin
from nav2_msgs.msg import SpeedLimit
from rclpy.action import ActionClient
from rclpy.duration import Duration
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from sensor_msgs.msg import CameraInfo, Image, LaserScan
from tf2_ros import Buffer, TransformException, TransformListener

from .ros2_msgs import DepthImageData, LaserScanData, NavState, Pose
from .ros2_params import Ros2Params

log = logging.getLogger(__name__)

_STATUS = {
    GoalStatus.STATUS_SUCCEEDED: NavState.SUCCEEDED,
    GoalStatus.STATUS_ABORTED: NavState.ABORTED,
    GoalStatus.STATUS_CANCELED: NavState.CANCELED,
}
_IMAGE_DTYPES = {"16UC1": np.uint16, "mono16": np.uint16, "32FC1": np.float32}


def _yaw_of(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _matrix_of(transform: Any) -> np.ndarray:
    t, q = transform.translation, transform.rotation
    x, y, z, w = q.x, q.y, q.z, q.w
    m = np.eye(4)
    m[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    m[:3, 3] = (t.x, t.y, t.z)
    return m


def _stamp_s(stamp: Any) -> float:
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


class RclpyAdapter:
    """``RosAdapter`` on a real ROS 2 graph."""

    def __init__(self, robot_id: str, params: Ros2Params, node_args: Sequence[str] = ()) -> None:
        self.params = params
        self._own_context = not rclpy.ok()
        if self._own_context:
            rclpy.init(args=list(node_args) or None)
        self.node = Node(f"asyncscan_agent_{robot_id.replace('-', '_')}")
        self._lock = threading.RLock()  # a goal future may complete inside add_done_callback
        self._state = NavState.IDLE
        self._goal_handle: Any = None
        self._generation = 0  # goals sent; callbacks of superseded goals are ignored
        self._queue: list[Pose] = []  # remaining poses in navigate_to_pose mode
        self._scan: LaserScanData | None = None
        self._depth: DepthImageData | None = None
        self._info_k: tuple[float, ...] | None = None
        self._closed = False
        self.tf_buffer = Buffer()
        self.tf_listener = TransformListener(self.tf_buffer, self.node)
        if params.nav_action == "navigate_through_poses":
            self._nav = ActionClient(self.node, NavigateThroughPoses, "navigate_through_poses")
        else:
            self._nav = ActionClient(self.node, NavigateToPose, "navigate_to_pose")
        self._spin = ActionClient(self.node, Spin, params.spin_action)
        self._speed_pub = self.node.create_publisher(SpeedLimit, params.speed_limit_topic, 10)
        self.node.create_subscription(LaserScan, params.scan_topic, self._on_scan, qos_profile_sensor_data)
        self.node.create_subscription(Image, params.depth_topic, self._on_depth, qos_profile_sensor_data)
        self.node.create_subscription(CameraInfo, params.camera_info_topic, self._on_info, qos_profile_sensor_data)
        self._executor = MultiThreadedExecutor(num_threads=2)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._executor.spin, name="rclpy-executor", daemon=True)
        self._thread.start()

    # ---------------------------------------------------------------- readiness
    def wait_ready(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        checks = (
            ("a transform " + f"{self.params.map_frame} -> {self.params.base_frame}", lambda: self.latest_pose()),
            (f"a LaserScan on {self.params.scan_topic}", lambda: self._scan),
            (f"a depth image on {self.params.depth_topic} with {self.params.camera_info_topic}",
             lambda: self._depth),
        )
        for what, check in checks:
            while check() is None:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"ROS 2 not ready after {timeout_s:.0f} s: no {what}")
                time.sleep(0.1)
        for name, client in (("NavigateThroughPoses/NavigateToPose", self._nav), ("Spin", self._spin)):
            left = max(0.1, deadline - time.monotonic())
            if not client.wait_for_server(timeout_sec=left):
                raise RuntimeError(f"Nav2's {name} action server is not up (is nav2_bringup running?)")

    # ---------------------------------------------------------------- goals
    def _pose_stamped(self, pose: Pose) -> PoseStamped:
        msg = PoseStamped()
        msg.header.frame_id = self.params.map_frame
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.pose.position.x, msg.pose.position.y = float(pose[0]), float(pose[1])
        msg.pose.orientation.z = math.sin(pose[2] / 2.0)
        msg.pose.orientation.w = math.cos(pose[2] / 2.0)
        return msg

    def send_nav_goal(self, poses: Sequence[Pose], speed: float) -> None:
        self.set_velocity_limit(speed)
        with self._lock:
            self._cancel_locked()
            self._generation += 1
            self._state = NavState.ACTIVE
            if self.params.nav_action == "navigate_through_poses":
                goal: Any = NavigateThroughPoses.Goal()
                stamped = [self._pose_stamped(p) for p in poses]
                if isinstance(goal.poses, list):  # Humble, Jazzy: PoseStamped[]
                    goal.poses = stamped
                else:  # Kilted and later: nav_msgs/Goals
                    goal.poses.header.frame_id = self.params.map_frame
                    goal.poses.goals = stamped
                self._queue = []
            else:
                self._queue = list(poses[1:])
                goal = NavigateToPose.Goal()
                goal.pose = self._pose_stamped(poses[0])
            self._send(self._nav, goal, self._generation)

    def spin(self, angle: float) -> None:
        with self._lock:
            self._cancel_locked()
            self._generation += 1
            self._state = NavState.ACTIVE
            self._queue = []
            goal = Spin.Goal()
            goal.target_yaw = float(angle)
            goal.time_allowance = Duration(seconds=max(10.0, 4.0 * abs(angle) / 0.5)).to_msg()
            self._send(self._spin, goal, self._generation)

    def _send(self, client: ActionClient, goal: Any, generation: int) -> None:
        future = client.send_goal_async(goal)
        future.add_done_callback(lambda f: self._on_goal_response(f, client, generation))

    def _on_goal_response(self, future: Any, client: ActionClient, generation: int) -> None:
        handle = future.result()
        with self._lock:
            if generation != self._generation:
                if handle is not None and handle.accepted:
                    handle.cancel_goal_async()
                return
            if handle is None or not handle.accepted:
                log.warning("Nav2 rejected the goal")
                self._state = NavState.ABORTED
                return
            self._goal_handle = handle
        handle.get_result_async().add_done_callback(lambda f: self._on_result(f, client, generation))

    def _on_result(self, future: Any, client: ActionClient, generation: int) -> None:
        status = future.result().status
        with self._lock:
            if generation != self._generation:
                return
            self._goal_handle = None
            state = _STATUS.get(status, NavState.ABORTED)
            if state is NavState.SUCCEEDED and self._queue:  # navigate_to_pose: the next waypoint
                goal = NavigateToPose.Goal()
                goal.pose = self._pose_stamped(self._queue.pop(0))
                self._send(client, goal, generation)
                return
            self._state = state

    def _cancel_locked(self) -> None:
        if self._goal_handle is not None:
            self._goal_handle.cancel_goal_async()
            self._goal_handle = None
        self._queue = []

    def cancel(self) -> None:
        with self._lock:
            self._cancel_locked()
            self._generation += 1
            if self._state is NavState.ACTIVE:
                self._state = NavState.CANCELED

    def nav_status(self) -> NavState:
        with self._lock:
            return self._state

    def set_velocity_limit(self, speed: float) -> None:
        msg = SpeedLimit()
        msg.header.frame_id = self.params.base_frame
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.percentage = False
        msg.speed_limit = float(speed)
        self._speed_pub.publish(msg)

    # ---------------------------------------------------------------- sensors
    def _lookup(self, frame: str, stamp: Any = None) -> Any | None:
        when = Time() if stamp is None else Time.from_msg(stamp)
        try:
            return self.tf_buffer.lookup_transform(self.params.map_frame, frame, when)
        except TransformException:
            if stamp is None:
                return None
            try:  # the message is newer than the last transform: take the latest one
                return self.tf_buffer.lookup_transform(self.params.map_frame, frame, Time())
            except TransformException:
                return None

    def latest_pose(self) -> Pose | None:
        tf = self._lookup(self.params.base_frame)
        if tf is None:
            return None
        t = tf.transform
        return (float(t.translation.x), float(t.translation.y), _yaw_of(t.rotation))

    def _on_scan(self, msg: Any) -> None:
        tf = self._lookup(msg.header.frame_id, msg.header.stamp)
        if tf is None:
            return
        t = tf.transform
        self._scan = LaserScanData(
            angle_min=float(msg.angle_min), angle_increment=float(msg.angle_increment),
            range_min=float(msg.range_min), range_max=float(msg.range_max),
            ranges=np.asarray(msg.ranges, dtype=np.float32),
            pose=(float(t.translation.x), float(t.translation.y), _yaw_of(t.rotation)),
            stamp=_stamp_s(msg.header.stamp),
        )

    def _on_info(self, msg: Any) -> None:
        self._info_k = tuple(float(v) for v in msg.k)

    def _on_depth(self, msg: Any) -> None:
        dtype = _IMAGE_DTYPES.get(msg.encoding)
        if dtype is None or self._info_k is None:
            if dtype is None:
                log.warning("depth image encoding %r not supported (16UC1 or 32FC1)", msg.encoding)
            return
        frame = self.params.camera_frame or msg.header.frame_id
        cam = self._lookup(frame, msg.header.stamp)
        base = self._lookup(self.params.base_frame, msg.header.stamp)
        if cam is None or base is None:
            return
        row = np.frombuffer(bytes(msg.data), dtype=np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<"))
        width = msg.step // np.dtype(dtype).itemsize
        data = row.reshape(msg.height, width)[:, : msg.width].astype(dtype)
        b = base.transform
        self._depth = DepthImageData(
            encoding=msg.encoding, data=data, k=self._info_k, world_from_camera=_matrix_of(cam.transform),
            robot_pose=(float(b.translation.x), float(b.translation.y), _yaw_of(b.rotation)),
            stamp=_stamp_s(msg.header.stamp),
        )

    def latest_scan(self) -> LaserScanData | None:
        return self._scan

    def latest_depth(self, sensor: str) -> DepthImageData | None:
        return self._depth

    def tick(self, dt: float) -> None:
        if not self._thread.is_alive() and not self._closed:
            raise RuntimeError("the rclpy executor thread died")

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self.cancel()
            self._executor.shutdown(timeout_sec=2.0)
            self.node.destroy_node()
        finally:
            if self._own_context and rclpy.ok():
                rclpy.shutdown()
