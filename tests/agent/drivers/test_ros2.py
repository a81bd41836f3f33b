"""What the ROS 2 driver asks of ROS, and its conversions of ROS-shaped data (on the fake ROS side)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from agent.core import AgentCore
from agent.drivers.ros2 import (
    Ros2Driver,
    Ros2Error,
    connect_ros2_driver,
    depth_image_to_reading,
    laser_scan_to_reading,
    route_to_poses,
)
from agent.drivers.ros2_fake import FakeRosAdapter
from agent.drivers.ros2_msgs import DepthImageData, LaserScanData
from agent.drivers.ros2_params import Ros2Params
from protocol import DepthFrame, Mode, Task, TaskKind, TaskPath

from ..conftest import Outbox

K = (100.0, 0.0, 40.0, 0.0, 100.0, 30.0, 0.0, 0.0, 1.0)


def test_the_driver_does_not_import_rclpy() -> None:
    code = ("import sys, agent.drivers.ros2, agent.drivers.ros2_fake; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'nav2_msgs', 'tf2_ros')]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


@pytest.mark.skipif(__import__("importlib").util.find_spec("rclpy") is not None, reason="ROS 2 is sourced here")
def test_without_ros2_the_error_says_to_source_it() -> None:
    with pytest.raises(Ros2Error, match="source ROS 2"):
        connect_ros2_driver("tb3_1")


def test_a_grid_route_becomes_its_corners_facing_along_it() -> None:
    steps = np.stack([np.arange(1, 81) * 0.05, np.zeros(80)], axis=1)  # 4 m along +x
    up = np.stack([np.full(20, 4.0), np.arange(1, 21) * 0.05], axis=1)  # then 1 m along +y
    stairs = np.array([[4.0 + 0.05 * ((i + 1) // 2), 1.0 + 0.05 * (i // 2)] for i in range(1, 21)])  # diagonal
    poses = route_to_poses((0.0, 0.0, 0.0), np.vstack([steps, up, stairs]), tolerance=0.1, final_heading=math.pi)
    corners = np.array([(4.0, 0.0), (4.0, 1.0), stairs[-1]])
    assert len(poses) == 3 and np.allclose([p[:2] for p in poses], corners, atol=0.051)
    assert poses[0][2] == pytest.approx(0.0) and poses[1][2] == pytest.approx(math.pi / 2)
    assert poses[-1][2] == math.pi
    assert route_to_poses((1.0, 1.0, 0.3), np.array([[1.0, 1.0]]), 0.1, None) == [(1.0, 1.0, 0.3)]
    with pytest.raises(ValueError):
        route_to_poses((0, 0, 0), np.empty((0, 2)), 0.1, None)


def test_move_along_sends_one_goal_with_the_route(ros2: tuple[Ros2Driver, FakeRosAdapter]) -> None:
    driver, fake = ros2
    driver.move_along(np.array([[2.0, 1.0], [2.0, 2.5]]), 0.15)
    assert len(fake.goals) == 1
    (a, b) = fake.goals[0]
    assert a == pytest.approx((2.0, 1.0, 0.0)) and b == pytest.approx((2.0, 2.5, math.pi / 2))


def test_mode_profiles_set_the_speed_limit(ros2: tuple[Ros2Driver, FakeRosAdapter]) -> None:
    driver, fake = ros2
    p = driver.params
    assert fake.velocity_limits == [p.explorer_speed]
    assert driver.set_mode(Mode.RECONSTRUCTOR) == p.mode_switch_s
    assert driver.set_mode(Mode.RECONSTRUCTOR) == 0.0
    driver.set_mode(Mode.EXPLORER)
    assert fake.velocity_limits == [p.explorer_speed, p.reconstructor_speed, p.explorer_speed]


def test_near_profile_drops_far_depth(ros2: tuple[Ros2Driver, FakeRosAdapter]) -> None:
    driver, _ = ros2
    head = driver.scan_depth("head")
    hand = driver.scan_hand((1.0, 1.0, 0.3, 0.0, 0.0))
    assert hand.max_range == driver.params.reconstructor_max_range < head.max_range
    assert np.count_nonzero(hand.depth_mm) < np.count_nonzero(head.depth_mm)
    assert hand.depth_mm.max() <= driver.params.reconstructor_max_range * 1000


def test_laser_scan_non_returns_become_inf() -> None:
    scan = LaserScanData(angle_min=-1.0, angle_increment=0.5, range_min=0.12, range_max=3.5,
                         ranges=np.array([0.0, np.nan, np.inf, 0.05, 4.0, 1.25], dtype=np.float32), pose=(1, 2, 3))
    r = laser_scan_to_reading(scan)
    assert r.ranges.tolist()[:5] == [math.inf] * 5 and r.ranges[5] == np.float32(1.25)
    assert r.angles.tolist() == pytest.approx([-1.0, -0.5, 0.0, 0.5, 1.0, 1.5])
    assert (r.x, r.y, r.theta, r.max_range) == (1.0, 2.0, 3.0, 3.5)
    with pytest.raises(Ros2Error):
        laser_scan_to_reading(LaserScanData(0.0, 0.0, 0.1, 3.5, np.ones(3, np.float32), (0, 0, 0)))


def test_depth_encodings() -> None:
    metres = np.array([[0.5, np.nan], [2.0, 9.0]], dtype=np.float32)
    img = DepthImageData("32FC1", metres, K, np.eye(4), (0.0, 0.0, 0.0))
    r = depth_image_to_reading(img, "head", 0.3, 3.0)
    assert r.depth_mm.dtype == np.uint16 and r.depth_mm.tolist() == [[500, 0], [2000, 0]]
    mm = DepthImageData("16UC1", np.array([[250, 1200]], dtype=np.uint16), K, np.eye(4), (0.0, 0.0, 0.0))
    assert depth_image_to_reading(mm, "hand", 0.2, 1.0).depth_mm.tolist() == [[250, 0]]
    assert (r.fx, r.fy, r.cx, r.cy) == (100.0, 100.0, 40.0, 30.0)
    with pytest.raises(Ros2Error, match="encoding"):
        depth_image_to_reading(DepthImageData("rgb8", metres, K, np.eye(4), (0, 0, 0)), "head", 0.3, 3.0)
    with pytest.raises(Ros2Error, match="focal"):
        depth_image_to_reading(DepthImageData("32FC1", metres, (0.0,) * 9, np.eye(4), (0, 0, 0)), "head", 0.3, 3.0)


def test_missing_sensor_data_is_a_clear_error() -> None:
    class Silent(FakeRosAdapter):
        def latest_scan(self):  # type: ignore[no-untyped-def]
            return None

        def latest_depth(self, sensor):  # type: ignore[no-untyped-def]
            return None

    driver = Ros2Driver(Silent(), Ros2Params())
    with pytest.raises(Ros2Error, match="/scan"):
        driver.scan_lidar()
    with pytest.raises(Ros2Error, match="depth"):
        driver.scan_depth("head")


def test_a_relocalisation_jump_is_not_travel(ros2: tuple[Ros2Driver, FakeRosAdapter]) -> None:
    driver, fake = ros2
    fake._pose = (4.0, 3.0, 0.0)  # AMCL re-initialised far away
    driver.advance(0.1)
    assert driver.distance_travelled() == 0.0


def test_params_validate_themselves() -> None:
    with pytest.raises(ValueError, match="nav_action"):
        Ros2Params(nav_action="teleport")
    with pytest.raises(ValueError, match="explorer_speed"):
        Ros2Params(explorer_speed=-1.0)
    with pytest.raises(ValueError, match="unknown"):
        Ros2Params.from_dict({"warp": 9})
    with pytest.raises(ValueError, match="reconstructor_min_range"):
        Ros2Params(reconstructor_min_range=2.0)
    assert Ros2Params.from_dict({"robot_radius": 0.105}).robot_radius == 0.105


def test_the_agent_runs_a_task_path_on_the_ros2_driver(ros2: tuple[Ros2Driver, FakeRosAdapter]) -> None:
    """Turn-around, an exploration viewpoint and a reconstruction viewpoint, as the center sends them."""
    driver, fake = ros2
    out = Outbox()
    agent = AgentCore("m", "tb3_1", driver, out)
    tasks = [
        Task(id="t0", kind=TaskKind.TURNAROUND, x=1.0, y=1.0, theta=0.0),
        Task(id="e1", kind=TaskKind.EXPLORATION, x=3.0, y=2.0, theta=1.0, route=[(2.0, 1.5), (3.0, 2.0)]),
        Task(id="r1", kind=TaskKind.RECONSTRUCTION, x=4.0, y=2.0, theta=0.0, viewpoint=(4.3, 2.0, 0.6, 0.0, -0.2),
             target=(5.0, 2.0, 0.4), views=[(4.3, 2.0, 0.6, 0.0, -0.2)]),
    ]
    assert agent.on_path(TaskPath(mission_id="m", robot_id="tb3_1", revision=0, tasks=tasks))
    t = 0.0
    while agent.index < 3 and t < 120:
        t += 0.1
        driver.advance(0.1)
        agent.step(t)
    assert agent.index == 3 and agent.stats.tasks_done == 3 and agent.stats.tasks_failed == 0
    frames = [m for m in out.of("depth") if isinstance(m, DepthFrame)]
    assert {f.sensor for f in frames} == {"head", "hand"}
    assert agent.stats.mode_switches == 1 and fake.velocity_limits[-1] == driver.params.reconstructor_speed
    assert math.hypot(driver.pose()[0] - 4.0, driver.pose()[1] - 2.0) < 0.05
    assert out.of("lidar")
