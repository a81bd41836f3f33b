"""Contacts with unmapped obstacles are remembered and kept out of later routes."""

from __future__ import annotations

import numpy as np

from center.core.bumps import BUMP_RADIUS_M, MAX_BUMPS, Bumps, bump_point
from center.core.params import MissionParams
from center.core.world_map import WorldMap
from center.mapping.occupancy import FREE, OCCUPIED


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
