"""The ``Driver`` contract: what ``AgentCore`` relies on, checked on every driver (see conftest's ``case``).

Motion is non-blocking (``move_along``/``rotate`` start it, ``advance`` lets time pass, ``motion_status``
reports), scans have fixed shapes, dtypes and units, ``set_mode`` returns the switch time, and
``close`` may be called twice.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from agent.drivers.base import DepthReading, Driver, MotionStatus
from protocol import Mode

from .conftest import DriverCase


def run_until_settled(driver: Driver, max_s: float = 60.0, dt: float = 0.1) -> float:
    """Advance until the motion is over; returns the time it took."""
    t = 0.0
    while driver.motion_status() in (MotionStatus.MOVING, MotionStatus.SWITCHING) and t < max_s:
        driver.advance(dt)
        t += dt
    return t


def angle_diff(a: float, b: float) -> float:
    return (a - b + math.pi) % (2 * math.pi) - math.pi


def test_starts_idle_at_a_finite_pose(case: DriverCase) -> None:
    assert case.driver.motion_status() is MotionStatus.IDLE
    assert all(math.isfinite(v) for v in case.driver.pose())
    assert case.driver.robot_radius > 0
    assert case.driver.distance_travelled() == 0.0


def test_move_along_reaches_the_goal(case: DriverCase) -> None:
    d = case.driver
    x0, y0, _ = d.pose()
    d.move_along(np.array([case.goal]), d.speed(Mode.EXPLORER), final_heading=math.pi / 2)
    d.advance(0.1)
    assert d.motion_status() is MotionStatus.MOVING
    took = run_until_settled(d)
    assert d.motion_status() is MotionStatus.ARRIVED
    x, y, theta = d.pose()
    assert math.hypot(x - case.goal[0], y - case.goal[1]) < 0.1
    assert abs(angle_diff(theta, math.pi / 2)) < 0.05
    length = math.hypot(case.goal[0] - x0, case.goal[1] - y0)
    assert length * 0.9 < d.distance_travelled() < length * 1.3
    assert took >= length / d.speed(Mode.EXPLORER) * 0.9  # no faster than the commanded speed


def test_a_goal_inside_a_wall_is_blocked(case: DriverCase) -> None:
    d = case.driver
    d.move_along(np.array([case.wall]), d.speed(Mode.EXPLORER))
    run_until_settled(d)
    assert d.motion_status() is MotionStatus.BLOCKED
    x, y, _ = d.pose()
    assert math.hypot(x - case.wall[0], y - case.wall[1]) > 0.05


def test_stop_halts_the_motion(case: DriverCase) -> None:
    d = case.driver
    d.move_along(np.array([case.goal]), d.speed(Mode.EXPLORER))
    for _ in range(10):
        d.advance(0.1)
    d.stop()
    here = d.pose()
    for _ in range(20):
        d.advance(0.1)
    assert d.motion_status() not in (MotionStatus.MOVING, MotionStatus.ARRIVED)
    assert np.allclose(d.pose(), here, atol=1e-6)


@pytest.mark.parametrize("angle", [math.pi / 2, -math.pi / 3])
def test_rotate_turns_in_place(case: DriverCase, angle: float) -> None:
    d = case.driver
    x0, y0, th0 = d.pose()
    d.rotate(angle)
    d.advance(0.05)
    assert d.motion_status() is MotionStatus.MOVING
    run_until_settled(d)
    x, y, th = d.pose()
    assert abs(angle_diff(th, th0 + angle)) < 0.05
    assert math.hypot(x - x0, y - y0) < 1e-6


def test_full_turn_comes_back_to_the_start_heading(case: DriverCase) -> None:
    d = case.driver
    th0 = d.pose()[2]
    d.rotate(2 * math.pi)
    seen = []
    t = 0.0
    while d.motion_status() is MotionStatus.MOVING and t < 30:
        d.advance(0.1)
        t += 0.1
        seen.append(d.pose()[2])
    assert t > 2.0, "a full turn takes time"
    assert abs(angle_diff(d.pose()[2], th0)) < 0.05
    assert max(abs(angle_diff(a, th0)) for a in seen) > 3.0  # it really went round


def test_set_mode_returns_the_switch_time(case: DriverCase) -> None:
    d = case.driver
    assert d.set_mode(Mode.EXPLORER) == 0.0  # already there
    duration = d.set_mode(Mode.RECONSTRUCTOR)
    assert math.isfinite(duration) and duration > 0
    assert d.motion_status() is MotionStatus.SWITCHING
    t = 0.0
    while d.motion_status() is MotionStatus.SWITCHING and t < duration + 5:
        d.advance(0.1)
        t += 0.1
    assert d.motion_status() is MotionStatus.IDLE
    assert duration - 0.11 <= t <= duration + 0.11
    assert 0 < d.speed(Mode.RECONSTRUCTOR) < d.speed(Mode.EXPLORER)
    assert d.set_mode(Mode.EXPLORER) > 0


def test_lidar_scan_shapes_and_ranges(case: DriverCase) -> None:
    r = case.driver.scan_lidar()
    assert r.angles.dtype == np.float32 and r.ranges.dtype == np.float32
    assert r.angles.ndim == 1 and r.angles.shape == r.ranges.shape and r.angles.size >= 90
    assert np.all(np.isfinite(r.angles))
    finite = r.ranges[np.isfinite(r.ranges)]
    assert finite.size > r.ranges.size // 2, "a robot in a room sees walls"
    assert np.all(finite > 0) and np.all(finite <= r.max_range)
    assert np.all(np.isinf(r.ranges[~np.isfinite(r.ranges)]))  # no NaN: a non-return is inf
    assert np.allclose((r.x, r.y), case.driver.pose()[:2], atol=0.3)


def _check_depth(r: DepthReading, driver: Driver) -> None:
    assert r.depth_mm.dtype == np.uint16 and r.depth_mm.ndim == 2
    h, w = r.depth_mm.shape
    assert r.fx > 0 and r.fy > 0 and 0 <= r.cx <= w and 0 <= r.cy <= h
    pose = np.asarray(r.world_from_camera)
    assert pose.shape == (4, 4) and np.allclose(pose[3], [0, 0, 0, 1])
    rot = pose[:3, :3]
    assert np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) and np.isclose(np.linalg.det(rot), 1.0)
    assert 0 < r.min_range < r.max_range
    valid = r.depth_mm[r.depth_mm > 0]
    assert valid.size > 0.2 * r.depth_mm.size, "the camera sees the room"
    assert valid.min() >= r.min_range * 1000 - 1 and valid.max() <= r.max_range * 1000 + 1
    x, y, _ = driver.pose()
    assert (r.x, r.y) == pytest.approx((x, y), abs=0.3)
    assert math.hypot(pose[0, 3] - x, pose[1, 3] - y) < 1.5


def test_head_depth_frame(case: DriverCase) -> None:
    r = case.driver.scan_depth("head", 0.0)
    assert r.sensor == "head"
    _check_depth(r, case.driver)


def test_hand_frame_or_its_stand_in(case: DriverCase) -> None:
    d = case.driver
    x, y, th = d.pose()
    view = (x + 0.3 * math.cos(th), y + 0.3 * math.sin(th), 0.8, th, 0.0)
    r = d.scan_hand(view)
    assert r.sensor == "hand"
    _check_depth(r, d)
    if case.has_arm:
        assert d.arm_reach() > 0
    else:  # the head camera's near profile stands in for the hand camera
        assert d.arm_reach() == 0.0
        assert r.max_range <= d.scan_depth("head").max_range
    with pytest.raises(ValueError):
        d.scan_depth("tail")


def test_head_tilts(case: DriverCase) -> None:
    tilts = case.driver.head_tilts(5)
    assert 1 <= len(tilts) <= 5 and all(isinstance(t, float) and math.isfinite(t) for t in tilts)


def test_bad_motion_input_is_refused(case: DriverCase) -> None:
    d = case.driver
    with pytest.raises(ValueError):
        d.move_along(np.array([case.goal]), 0.0)
    with pytest.raises(ValueError):
        d.move_along(np.array([[math.nan, 1.0]]), 0.2)


def test_close_is_idempotent(case: DriverCase) -> None:
    case.driver.close()
    case.driver.close()
