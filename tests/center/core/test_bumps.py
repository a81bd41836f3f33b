"""Contacts with unmapped obstacles are remembered and kept out of later routes."""

from __future__ import annotations

import numpy as np
import pytest

from center.core.bumps import BUMP_RADIUS_M, MAX_BUMPS, Bumps, bump_point
from center.core.mission import MissionCore
from center.core.params import MissionParams
from center.core.world_map import WorldMap
from center.mapping.occupancy import FREE, OCCUPIED
from protocol import Mode, Pose2D, RobotState, RobotStatus, Task, TaskKind


def test_the_bump_lies_ahead_along_the_route_segment_the_robot_stopped_on() -> None:
    route = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    assert np.allclose(bump_point(route, np.array([1.0, 0.02]), 0.4), [1.4, 0.02])
    assert np.allclose(bump_point(route, np.array([2.0, 0.5]), 0.4), [2.0, 0.9])  # on the second leg
    assert bump_point(route, np.array([2.0, 2.0]), 0.4) is None  # arrived: nothing was in the way
    assert bump_point(np.array([[1.0, 1.0]]), np.array([0.0, 1.0]), 0.4) is not None  # a bare target


def test_bumps_are_one_per_spot_finite_and_bounded() -> None:
    b = Bumps()
    assert b.add(np.array([1.0, 1.0])) and not b.add(np.array([1.05, 1.0]))
    assert not b.add(np.array([np.nan, 1.0]))
    assert b.add(np.array([2.0, 1.0])) and len(b) == 2
    assert Bumps(b.to_json()).discs.shape == (2, 3) and Bumps(b.to_json()).discs[0, 2] == BUMP_RADIUS_M
    full = Bumps(np.column_stack([np.arange(MAX_BUMPS), np.zeros(MAX_BUMPS), np.full(MAX_BUMPS, 0.1)]))
    assert not full.add(np.array([-5.0, -5.0]))


def test_one_failure_marks_nothing_a_second_from_the_same_place_marks_both() -> None:
    b = Bumps()
    assert b.contact(np.array([0.0, 0.0]), np.array([0.4, 0.0])) == [] and len(b) == 0
    assert b.contact(np.array([5.0, 0.0]), np.array([5.4, 0.0])) == []  # elsewhere: still unconfirmed
    marked = b.contact(np.array([0.05, 0.0]), np.array([0.05, 0.4]))  # stuck: fails again from there
    assert len(marked) == 2 and len(b) == 2
    assert b.contact(np.array([np.inf, 0.0]), np.array([0.0, 0.0])) == []


def test_a_snapshot_marks_bumps_occupied_and_keeps_robots_free() -> None:
    wm = WorldMap(MissionParams(map_extent_m=8.0))
    c = wm.lidar.shape[0] // 2
    wm.lidar.set_states(np.full((60, 60), FREE, dtype=np.int8), (c - 30, c + 30, c - 30, c + 30))
    wm._version += 1
    robot = np.array([[0.0, 0.0, 0.3]])
    spot = np.array([[0.4, 0.0, BUMP_RADIUS_M]])
    cells = lambda snap, xy: snap.grid.state()[tuple(snap.grid.world_to_cell(np.array(xy)))]  # noqa: E731
    assert (cells(wm.snapshot(robot), [[0.4, 0.0]]) == FREE).all()
    after = wm.snapshot(robot, spot)
    assert (cells(after, [[0.4, 0.0], [0.45, 0.05]]) == OCCUPIED).all()
    assert (cells(after, [[0.0, 0.0], [0.25, 0.0]]) == FREE).all()  # the robot's own footprint


def test_a_contact_is_forgotten_ttl_after_it_was_last_confirmed() -> None:
    b = Bumps(ttl_s=60.0)
    assert b.add(np.array([1.0, 1.0]), now=10.0) and b.add(np.array([3.0, 1.0]), now=10.0)
    assert not b.add(np.array([1.02, 1.0]), now=50.0)  # the same spot again: its time is renewed
    assert b.expire(69.0) == 0 and len(b) == 2
    assert b.expire(71.0) == 1 and np.allclose(b.discs[:, :2], [[1.0, 1.0]])
    assert b.expire(111.0) == 1 and len(b) == 0


def test_a_robot_standing_on_a_contact_clears_it() -> None:
    b = Bumps()
    b.add(np.array([1.0, 1.0]))
    b.add(np.array([2.0, 1.0]))
    assert b.clear_at(np.array([1.0, 1.0 + BUMP_RADIUS_M * 1.5])) == 0  # beside it: proves nothing
    assert b.clear_at(np.array([[np.nan, 0.0], [2.05, 1.0]])) == 1
    assert np.allclose(b.discs[:, :2], [[1.0, 1.0]])


def test_contacts_keep_their_times_across_a_restart_and_older_stores_load() -> None:
    b = Bumps(ttl_s=30.0)
    b.add(np.array([1.0, 1.0]), now=5.0)
    again = Bumps(b.to_json(), ttl_s=30.0, now=100.0)
    assert again.stamps.tolist() == [5.0] and again.expire(100.0) == 1
    old = Bumps([[1.0, 1.0, BUMP_RADIUS_M]], ttl_s=30.0, now=100.0)  # (x, y, r) rows: confirmed at restore
    assert old.expire(120.0) == 0 and old.expire(131.0) == 1
    assert len(Bumps([])) == 0
    with pytest.raises(ValueError, match="ttl_s"):
        Bumps(ttl_s=0.0)


def _core_with_two_robots(ttl: float = 60.0) -> MissionCore:
    core = MissionCore(MissionParams(mission_id="m", bump_ttl_s=ttl))
    for rid, x in (("r0", 1.0), ("r1", 5.0)):
        core.handle_status(RobotStatus(mission_id="m", robot_id=rid, seq=1, sim_time=0.0,
                                       pose=Pose2D(x=x, y=1.0, theta=0.0), mode=Mode.EXPLORER, state=RobotState.IDLE))
    return core


def _fail_twice(core: MissionCore, to_x: float) -> None:
    """r0 at (1, 1) fails two tasks eastwards from the same place: stuck against something."""
    robot = core.robots["r0"]
    for k in range(2):
        task = Task(id=f"f{k}", kind=TaskKind.EXPLORATION, x=to_x, y=1.0, theta=0.0, route=[(1.0, 1.0), (to_x, 1.0)])
        robot.failed.add(task.id)
        core._task_finished(robot, task)


def test_a_contact_next_to_another_robot_is_that_robot_not_an_obstacle() -> None:
    core = _core_with_two_robots()
    core.robots["r1"].x, core.robots["r1"].y = 1.75, 1.0  # r1 stands right ahead of r0
    _fail_twice(core, 4.0)
    assert len(core.bumps) == 0
    core.robots["r1"].x = 5.0  # nobody there: an unmapped obstacle
    _fail_twice(core, 4.0)
    assert len(core.bumps) == 1 and np.allclose(core.bumps.discs[0, :2], [1.4, 1.0])  # both at one spot
    assert [e["type"] for e in core.events.recent].count("obstacle_bumped") == 1


def test_the_mission_forgets_contacts_a_robot_stood_on_or_ttl_after() -> None:
    core = _core_with_two_robots(ttl=30.0)
    _fail_twice(core, 4.0)
    spot = core.bumps.discs[0, :2].copy()
    assert len(core.bumps) == 1
    for seq, x in ((2, spot[0] - 0.2), (3, spot[0])):
        core.handle_status(RobotStatus(mission_id="m", robot_id="r1", seq=seq, sim_time=float(seq),
                                       pose=Pose2D(x=float(x), y=float(spot[1]), theta=0.0),
                                       mode=Mode.EXPLORER, state=RobotState.MOVING))
        assert len(core.bumps) == (1 if seq == 2 else 0)  # r1 drove over the spot: it was passable
    core.now = 10.0
    core.robots["r1"].x = 5.0
    _fail_twice(core, 4.0)
    assert len(core.bumps) == 1
    core.now = 41.0
    core._plan_round(list(core.robots.values()))  # a planning round forgets what was not confirmed for 30 s
    assert len(core.bumps) == 0
