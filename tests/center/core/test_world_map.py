"""The fused map: lidar and depth layers combined, small unknown holes filled for planning."""

from __future__ import annotations

import numpy as np

from center.core.params import MissionParams
from center.core.world_map import WorldMap, fill_small_unknown_holes
from center.mapping.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid


def _grid_with(states: np.ndarray) -> tuple[OccupancyGrid, tuple[int, int, int, int]]:
    grid = OccupancyGrid(0.05, 8.0)
    c = grid.shape[0] // 2
    win = (c - states.shape[0] // 2, c - states.shape[0] // 2 + states.shape[0],
           c - states.shape[1] // 2, c - states.shape[1] // 2 + states.shape[1])
    grid.set_states(states, win)
    return grid, win


def test_small_enclosed_holes_are_filled_but_not_open_unknown_or_obstacle_insides() -> None:
    st = np.full((60, 60), FREE, dtype=np.int8)
    st[:, 50:] = UNKNOWN  # unexplored space at the edge: stays unknown
    st[10:14, 10:14] = UNKNOWN  # a robot's shadow: 16 cells = 0.04 m2, enclosed by free space
    st[30:40, 20:30] = OCCUPIED
    st[33:37, 23:27] = UNKNOWN  # the inside of an obstacle: stays unknown
    st[40:58, 32:48] = UNKNOWN  # a big enclosed unknown room (0.72 m2): stays unknown
    grid, win = _grid_with(st)
    filled = fill_small_unknown_holes(grid, max_area_m2=0.5)
    out = grid.state(win)
    assert filled == 16
    assert (out[10:14, 10:14] == FREE).all()
    assert (out[:, 50:] == UNKNOWN).all()
    assert (out[33:37, 23:27] == UNKNOWN).all()
    assert (out[40:58, 32:48] == UNKNOWN).all()


def test_occupied_in_either_layer_wins() -> None:
    wm = WorldMap(MissionParams(map_extent_m=8.0))
    c = wm.lidar.shape[0] // 2
    win = (c, c + 3, c, c + 3)
    wm.lidar.set_states(np.array([[FREE, FREE, UNKNOWN]] * 3, dtype=np.int8), win)
    wm.depth.set_states(np.array([[OCCUPIED, UNKNOWN, FREE]] * 3, dtype=np.int8), win)
    wm._version += 1
    out = wm.combined().state(win)
    assert (out[:, 0] == OCCUPIED).all() and (out[:, 1] == FREE).all() and (out[:, 2] == FREE).all()


def test_a_weak_depth_speck_over_lidar_free_floor_is_left_out_real_obstacles_stay() -> None:
    wm = WorldMap(MissionParams(map_extent_m=8.0))
    c = wm.lidar.shape[0] // 2
    win = (c - 20, c + 20, c - 20, c + 20)
    wm.lidar.set_states(np.full((40, 40), FREE, dtype=np.int8), win)
    wm.depth.set_states(np.full((40, 40), FREE, dtype=np.int8), win)
    wm.depth.logodds[c, c] = 0.9  # one outlier hit: a speck
    wm.depth.logodds[c + 5 : c + 8, c + 5 : c + 8] = 0.9  # a 3 x 3 patch: a table top the lidar passes under
    wm.depth.logodds[c - 6, c - 6] = 3.0  # hit again and again: a thin real obstacle
    wm._version += 1
    out = wm.combined()
    st = out.state()
    assert wm.depth.state()[c, c] == OCCUPIED  # the speck really is occupied in the depth layer alone
    assert st[c, c] == FREE
    assert (st[c + 5 : c + 8, c + 5 : c + 8] == OCCUPIED).all()
    assert st[c - 6, c - 6] == OCCUPIED


def test_a_contact_on_a_trail_closes_it_the_trail_elsewhere_stays_open() -> None:
    """Trail cells count as traversable whatever the map says, but not within a robot radius of a contact:
    a robot stopped against something it drove past before must not be sent the same way again."""
    wm = WorldMap(MissionParams(map_extent_m=8.0))
    n = wm.lidar.shape[0]
    st = np.full((n, n), FREE, dtype=np.int8)
    c = n // 2
    st[:, c - 1 : c + 1] = OCCUPIED  # a wall across the map ...
    wm.lidar.set_states(st)
    wm._version += 1
    y0 = wm.lidar.cell_to_world(np.array([c]), np.array([c]))[0][1]
    trail = np.column_stack([np.linspace(-1.5, 1.5, 61), np.full(61, y0)])  # ... that a robot drove through
    a, b = np.array([[-1.5, y0]]), np.array([[1.5, y0]])
    open_ = wm.snapshot(trail_points=trail).planning
    assert np.isfinite(open_.distances(a, b)[0, 0])
    bumped = wm.snapshot(obstacle_discs=np.array([[0.0, y0, 0.1]]), trail_points=trail).planning
    assert np.isinf(bumped.distances(a, b)[0, 0])
    far = wm.snapshot(obstacle_discs=np.array([[0.0, y0 + 2.0, 0.1]]), trail_points=trail).planning
    assert np.isfinite(far.distances(a, b)[0, 0])
