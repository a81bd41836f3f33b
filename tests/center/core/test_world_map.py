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


def _room_seen_by_lidar(wm: WorldMap) -> None:
    """A 9 m x 3 m room: the lidar at (0.5, 1.5) maps all of it (walls at 10 m range)."""
    angles = np.linspace(-np.pi, np.pi, 1440, endpoint=False)
    x0, y0 = 0.5, 1.5
    dx, dy = np.cos(angles), np.sin(angles)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(dx > 0, (9.0 - x0) / dx, np.where(dx < 0, (0.0 - x0) / dx, np.inf))
        ty = np.where(dy > 0, (3.0 - y0) / dy, np.where(dy < 0, (0.0 - y0) / dy, np.inf))
    ranges = np.minimum(tx, ty)
    for _ in range(3):
        wm.lidar.integrate_lidar(x0, y0, 0.0, angles, ranges, 10.0)
    wm._version += 1


def _depth_of_wall(wm: WorldMap, x: float) -> None:
    """Head-camera points on the wall at ``x`` (the obstacle band) and the floor before it."""
    ys = np.linspace(0.1, 2.9, 60)
    wall = np.column_stack([np.full(60, x), ys, np.full(60, 0.6)])
    floor = np.column_stack([np.full(60, x - 0.5), ys, np.zeros(60)])
    for _ in range(3):
        wm.depth.integrate_points(np.array([x - 3.0, 1.5, 1.05]), np.vstack([wall, floor]))
    wm._version += 1


def test_walls_the_lidar_mapped_and_no_camera_saw_are_targets_until_a_camera_sees_them() -> None:
    wm = WorldMap(MissionParams(map_extent_m=24.0, unseen_obstacle_targets=True))
    _room_seen_by_lidar(wm)
    _depth_of_wall(wm, 0.0)  # the camera saw the near wall only
    cells = wm.snapshot().unseen
    assert cells is not None and len(cells) > 50
    grid = wm.combined()
    iy, ix = grid.world_to_cell(cells)
    assert (grid.logodds[iy, ix] < grid.params.free_threshold).all()  # free cells, where a view can look from
    mid = (cells[:, 1] > 0.3) & (cells[:, 1] < 2.7)  # away from the side walls, which no camera saw either
    assert not np.any(mid & (cells[:, 0] < 0.5))  # nothing beside the wall the camera saw
    assert np.any(mid & (cells[:, 0] > 8.7))  # beside the far wall the lidar alone mapped
    assert np.any(~mid)
    _depth_of_wall(wm, 9.0)  # a camera looks at the far wall
    left = wm.snapshot().unseen
    assert left is not None and len(left) and not np.any((left[:, 1] > 0.3) & (left[:, 1] < 2.7) & (left[:, 0] > 8.0))
    assert WorldMap(MissionParams(map_extent_m=24.0)).snapshot().unseen is None  # off by default
