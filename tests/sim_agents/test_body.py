"""Kinematic differential-drive body."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_agents.body import DiffDriveBody, wrap_angle
from sim_agents.params import BodySpec

SPEC = BodySpec()


def free_everywhere(xy: np.ndarray) -> np.ndarray:
    return np.ones(len(xy), dtype=bool)


def wall_at_x(x_wall: float):
    calls: list[np.ndarray] = []

    def free(xy: np.ndarray) -> np.ndarray:
        calls.append(np.array(xy))
        return xy[:, 0] < x_wall

    return free, calls


def run_until_done(body: DiffDriveBody, dt: float = 0.1, max_steps: int = 100000):
    total_active = 0.0
    for _ in range(max_steps):
        rep = body.advance(dt)
        total_active += rep.active_s
        if rep.status in ("arrived", "blocked"):
            return rep, total_active
    raise AssertionError("did not finish")


def test_follow_waypoints_distance_and_time():
    body = DiffDriveBody(SPEC, free_everywhere, pose=(0.0, 0.0, 0.0))
    body.follow(np.array([[2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]), speed=0.5, final_heading=0.0)
    assert body.busy
    rep, t = run_until_done(body, dt=0.07)
    assert rep.status == "arrived" and body.last_outcome == "arrived"
    x, y, th = body.pose
    assert (x, y) == pytest.approx((0.0, 1.0), abs=1e-9)
    assert th == pytest.approx(0.0, abs=1e-9)
    assert body.distance_travelled == pytest.approx(5.0, abs=1e-9)
    # 5 m at 0.5 m/s + turns of 90, 90 and 180 deg at 1 rad/s
    assert t == pytest.approx(5.0 / 0.5 + 2 * math.pi / SPEC.angular_speed, abs=1e-6)
    assert not body.busy
    assert body.advance(1.0).status == "idle"
    assert body.last_outcome == "arrived"


def test_default_speed_depends_on_mode():
    body = DiffDriveBody(SPEC, free_everywhere, mode="reconstructor")
    body.follow(np.array([[1.0, 0.0]]))
    rep = body.advance(2.0)
    assert rep.distance == pytest.approx(2.0 * SPEC.reconstructor_speed)
    assert rep.status == "moving"
    _, t = run_until_done(body)
    assert 2.0 + t == pytest.approx(1.0 / SPEC.reconstructor_speed)


def test_large_dt_spans_several_segments():
    body = DiffDriveBody(SPEC, free_everywhere)
    body.follow(np.array([[1.0, 0.0], [1.0, 1.0]]), speed=1.0)
    rep = body.advance(100.0)
    assert rep.status == "arrived"
    assert rep.active_s == pytest.approx(2.0 + math.pi / 2)
    assert rep.distance == pytest.approx(2.0)
    assert rep.rotated == pytest.approx(math.pi / 2)


def test_small_heading_error_is_absorbed():
    body = DiffDriveBody(SPEC, free_everywhere)
    body.follow(np.array([[10.0, 0.3]]), speed=1.0)  # ~1.7 deg off: no in-place turn
    rep = body.advance(100.0)
    assert rep.active_s == pytest.approx(math.hypot(10.0, 0.3))
    assert rep.rotated == 0.0


def test_blocked_stops_before_obstacle():
    free, calls = wall_at_x(1.53)
    body = DiffDriveBody(SPEC, free, pose=(0.0, 0.0, 0.0))
    body.follow(np.array([[3.0, 0.0]]), speed=0.6)
    rep, _ = run_until_done(body, dt=0.25)
    assert rep.status == "blocked" and body.status == "blocked"
    x, y, _ = body.pose
    assert x < 1.53 and x > 1.53 - 0.05 - 1e-9
    assert body.distance_travelled == pytest.approx(x)
    assert not body.busy  # queue cleared
    checked = np.concatenate(calls)
    steps = np.diff(np.concatenate([[0.0], checked[:, 0]]))
    assert steps.max() <= 0.05 + 1e-9  # every intermediate position was checked
    # asking again to go through stays blocked without moving
    body.follow(np.array([[3.0, 0.0]]), speed=0.6)
    rep = body.advance(1.0)
    assert rep.status == "blocked" and rep.distance == 0.0
    # going back is fine
    body.follow(np.array([[0.0, 0.0]]), speed=0.6)
    assert run_until_done(body)[0].status == "arrived"


def test_turn_around_and_rotate_to():
    body = DiffDriveBody(SPEC, free_everywhere, pose=(1.0, 2.0, 0.4))
    body.turn_around()
    rep, t = run_until_done(body, dt=0.3)
    assert rep.status == "arrived"
    assert t == pytest.approx(2 * math.pi / SPEC.angular_speed, abs=1e-9)
    assert body.pose == pytest.approx((1.0, 2.0, 0.4), abs=1e-9)
    assert body.distance_travelled == 0.0
    body.rotate_to(0.4 - 3.0)  # shortest way is 3 rad clockwise
    rep = body.advance(10.0)
    assert rep.active_s == pytest.approx(3.0)
    assert body.pose[2] == pytest.approx(wrap_angle(0.4 - 3.0))
    body.rotate_to(-math.pi + 0.1)  # crosses the +-pi seam: 0.4 - 3 = -2.6 -> -3.04, 0.44 rad
    assert body.advance(10.0).active_s == pytest.approx(abs(wrap_angle(-math.pi + 0.1 - (0.4 - 3.0))))


def test_mode_switch_blocks_motion():
    body = DiffDriveBody(SPEC, free_everywhere)
    assert body.set_mode("explorer") == 0.0
    assert body.set_mode("reconstructor") == SPEC.mode_switch_s
    assert body.mode == "reconstructor" and body.busy
    body.follow(np.array([[1.0, 0.0]]), speed=1.0)
    rep = body.advance(3.0)
    assert rep.status == "switching" and rep.distance == 0.0 and body.pose[:2] == (0.0, 0.0)
    rep = body.advance(2.5)  # 2 s to finish the switch, then 0.5 s of driving
    assert rep.distance == pytest.approx(0.5)
    assert rep.status == "moving"
    with pytest.raises(ValueError):
        body.set_mode("flying")  # type: ignore[arg-type]


def test_deterministic():
    def run():
        b = DiffDriveBody(SPEC, free_everywhere, pose=(0.3, -0.2, 1.0))
        b.follow(np.array([[1.0, 1.0], [-1.0, 2.0], [0.5, 0.5]]), speed=0.45, final_heading=2.0)
        poses = [b.pose for _ in range(200) if b.advance(0.13)]
        return poses, b.distance_travelled

    assert run() == run()


def test_bad_inputs():
    body = DiffDriveBody(SPEC, free_everywhere)
    with pytest.raises(ValueError):
        body.follow(np.zeros((3, 3)))
    with pytest.raises(ValueError):
        body.follow(np.zeros((1, 2)), speed=0.0)
    with pytest.raises(ValueError):
        body.advance(-1.0)
    with pytest.raises(ValueError):
        DiffDriveBody(SPEC, free_everywhere, mode="other")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        DiffDriveBody(SPEC, free_everywhere, pose=(math.nan, 0.0, 0.0))


def test_zero_length_path_arrives():
    body = DiffDriveBody(SPEC, free_everywhere, pose=(1.0, 1.0, 0.0))
    body.follow(np.array([[1.0, 1.0]]))
    assert body.advance(0.1).status == "arrived"


def test_a_body_holds_behind_another_then_reports_blocked():
    other = np.array([[2.0, 0.0, 0.3, 3.0]])  # x, y, radius, patience (s)
    body = DiffDriveBody(SPEC, free_everywhere, pose=(0.0, 0.0, 0.0), others=lambda: other)
    body.follow(np.array([[4.0, 0.0]]), speed=0.5)
    rep = body.advance(4.0)  # 1.4 m to contact at 0.5 m/s: 2.8 s, then it waits
    x = body.pose[0]
    assert rep.status == "moving" and 1.35 < x < 1.4 + 1e-9  # stopped short of the two radii (0.6 m)
    assert body.held_total_s == pytest.approx(4.0 - x / 0.5)
    rep = body.advance(1.0)
    assert rep.status == "moving" and rep.distance == 0.0
    rep = body.advance(2.0)  # 3 s of holding in all
    assert rep.status == "blocked" and body.pose[0] == x and not body.busy


def test_a_body_goes_on_when_the_other_moves_away_and_parts_from_an_overlap():
    other = np.array([[2.0, 0.0, 0.3, 3.0]])
    body = DiffDriveBody(SPEC, free_everywhere, pose=(0.0, 0.0, 0.0), others=lambda: other)
    body.follow(np.array([[4.0, 0.0]]), speed=0.5)
    body.advance(4.0)
    other[0, 1] = 2.0  # it drove off
    rep, _ = run_until_done(body)
    assert rep.status == "arrived" and body.pose[0] == pytest.approx(4.0)
    other[0, :2] = (4.2, 0.0)  # overlapping it now: moving away is allowed ...
    body.follow(np.array([[3.0, 0.0]]), speed=0.5)
    assert run_until_done(body)[0].status == "arrived"
    other[0, :2] = (2.9, 0.0)  # ... moving closer is not (the body already faces it: no turn first)
    body.follow(np.array([[2.0, 0.0]]), speed=0.5)
    rep = body.advance(1.0)
    assert rep.status == "moving" and rep.distance == 0.0


def test_without_others_bodies_pass_through_each_other():
    body = DiffDriveBody(SPEC, free_everywhere, pose=(0.0, 0.0, 0.0))
    body.follow(np.array([[4.0, 0.0]]), speed=0.5)
    assert run_until_done(body)[0].status == "arrived" and body.held_total_s == 0.0


def test_turning_in_place_is_counted_toward_waypoints_to_headings_and_all_round():
    body = DiffDriveBody(SPEC, free_everywhere, pose=(0.0, 0.0, 0.0))
    body.follow(np.array([[2.0, 0.0], [2.0, 2.0]]), speed=0.5, final_heading=math.pi)  # 0 + pi/2 + pi/2
    run_until_done(body)
    assert body.turning_total_s == pytest.approx(math.pi / SPEC.angular_speed, abs=1e-6)
    body.turn_around()
    run_until_done(body, dt=0.37)  # a turn spread over steps counts each step's share
    assert body.turning_total_s == pytest.approx(3 * math.pi / SPEC.angular_speed, abs=1e-6)
    body.follow(np.array([[2.0, 3.0]]), speed=0.5)  # facing west (pi) still: a quarter turn north first
    run_until_done(body)
    assert body.turning_total_s == pytest.approx(3.5 * math.pi / SPEC.angular_speed, abs=1e-6)
