"""PlanningGrid: coarsening/inflation, multi-source distances, routes."""

from __future__ import annotations

import numpy as np
import pytest

import center.planning.grid_paths as gp
from center.mapping import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from center.planning import PlanningGrid, densify_trail
from tests.center.grids import cell_centres, rect_grid

RES = 0.05


def make_grid(width: float, height: float, free_rects, wall_rects, unknown_rects=()) -> OccupancyGrid:
    """World [0,width]x[0,height]; rects are (x0, y0, x1, y1); later lists override earlier."""
    return rect_grid(width, height, free_rects, wall_rects, unknown_rects, margin_m=6.0, resolution_m=RES)


def box_walls(x0, y0, x1, y1, t=0.1):
    return [(x0 - t, y0 - t, x1 + t, y0), (x0 - t, y1, x1 + t, y1 + t), (x0 - t, y0, x0, y1), (x1, y0, x1 + t, y1)]


def corridor() -> OccupancyGrid:
    return make_grid(10, 2, [(0, 0, 10, 2)], box_walls(0, 0, 10, 2))


def wall_room() -> OccupancyGrid:
    """6 x 4 room with an internal wall at x in [2.95, 3.05] from y=0 to y=3 (gap above)."""
    return make_grid(6, 4, [(0, 0, 6, 4)], box_walls(0, 0, 6, 4) + [(2.95, 0, 3.05, 3.0)])


def test_corridor_distance_is_euclidean() -> None:
    pg = PlanningGrid.from_occupancy(corridor(), robot_radius=0.3)
    d = pg.distances(np.array([[1.0, 1.0]]), np.array([[9.0, 1.0], [5.0, 1.0]]))
    assert d.shape == (1, 2)
    assert d[0, 0] == pytest.approx(8.0, abs=0.15)
    assert d[0, 1] == pytest.approx(4.0, abs=0.15)


def test_distance_around_wall_is_longer() -> None:
    pg = PlanningGrid.from_occupancy(wall_room(), robot_radius=0.3)
    a, b = np.array([1.0, 1.0]), np.array([5.0, 1.0])
    d = float(pg.distances(a[None], b[None])[0, 0])
    # must pass over the wall tip at (3, 3) with ~0.35 m clearance
    tip = np.array([3.0, 3.0 + 0.35])
    expected = np.linalg.norm(tip - a) + np.linalg.norm(b - tip)
    assert d > 4.0 + 1.5
    # 8-connected (octile) grid distances overestimate the any-angle length by <= ~12 % here
    assert expected - 0.1 <= d <= expected * 1.12


def test_unreachable_and_unsnappable_are_inf() -> None:
    g = make_grid(8, 3, [(0, 0, 8, 3)], box_walls(0, 0, 8, 3) + [(3.95, 0, 4.05, 3)])
    pg = PlanningGrid.from_occupancy(g, robot_radius=0.3)
    d = pg.distances(np.array([[1.0, 1.5], [2.0, 1.5]]), np.array([[6.0, 1.5], [3.0, 1.5], [30.0, 30.0]]))
    assert np.isinf(d[:, 0]).all()
    assert np.isfinite(d[:, 1]).all()
    assert np.isinf(d[:, 2]).all()
    assert pg.route(np.array([1.0, 1.5]), np.array([6.0, 1.5])) is None


def test_thin_wall_survives_coarsening_and_blocks() -> None:
    # single fine cell wall (5 cm) must still separate the rooms after coarsening to 0.1
    g = make_grid(8, 3, [(0, 0, 8, 3)], box_walls(0, 0, 8, 3) + [(4.0, 0, 4.0 + RES, 3)])
    pg = PlanningGrid.from_occupancy(g, robot_radius=0.2, coarse_resolution=0.1)
    assert np.isinf(pg.distances(np.array([[1.0, 1.5]]), np.array([[7.0, 1.5]]))[0, 0])


def test_unknown_blocks_unless_unknown_is_free() -> None:
    g = make_grid(8, 3, [(0, 0, 8, 3)], box_walls(0, 0, 8, 3), unknown_rects=[(3.5, 0, 4.5, 3)])
    a, b = np.array([[1.0, 1.5]]), np.array([[7.0, 1.5]])
    assert np.isinf(PlanningGrid.from_occupancy(g).distances(a, b)[0, 0])
    d = PlanningGrid.from_occupancy(g, unknown_is_free=True).distances(a, b)[0, 0]
    assert d == pytest.approx(6.0, abs=0.2)


def test_robot_in_unknown_disc_snaps() -> None:
    # a robot's own footprint may look unknown: snapping must find the free space around it
    g = make_grid(6, 4, [(0, 0, 6, 4)], box_walls(0, 0, 6, 4), unknown_rects=[(1.7, 1.7, 2.3, 2.3)])
    pg = PlanningGrid.from_occupancy(g, robot_radius=0.3)
    assert not pg.is_traversable(np.array([2.0, 2.0]))
    assert pg.snap(np.array([[2.0, 2.0]]))[0] >= 0
    assert np.isfinite(pg.distances(np.array([[2.0, 2.0]]), np.array([[5.0, 2.0]]))[0, 0])
    # clearing the robot's own footprint removes the detour around the inflated blob
    pg = PlanningGrid.from_occupancy(g, robot_radius=0.3, clear_discs=np.array([[2.0, 2.0, 0.45]]))
    d = pg.distances(np.array([[2.0, 2.0]]), np.array([[5.0, 2.0]]))[0, 0]
    assert d == pytest.approx(3.0, abs=0.15)
    r = pg.route(np.array([2.0, 2.0]), np.array([5.0, 2.0]))
    assert r is not None and np.allclose(r[0], [2.0, 2.0]) and np.allclose(r[-1], [5.0, 2.0])


def test_route_collision_free_shortened_exact_endpoints() -> None:
    pg = PlanningGrid.from_occupancy(wall_room(), robot_radius=0.3)
    a, b = np.array([1.0, 1.0]), np.array([5.0, 1.0])
    r = pg.route(a, b)
    assert r is not None
    assert np.array_equal(r[0], a) and np.array_equal(r[-1], b)
    assert 3 <= r.shape[0] <= 6  # shortcut: a, (one or two corners), b
    assert pg.segment_clear(r[:-1], r[1:]).all()
    # never through the inflated wall
    assert np.all(r[1:-1, 1] > 3.0)
    length = np.linalg.norm(np.diff(r, axis=0), axis=1).sum()
    d = pg.distances(a[None], b[None])[0, 0]
    assert length <= d + 1e-6
    assert length >= np.linalg.norm(b - a)


def test_route_through_chain() -> None:
    pg = PlanningGrid.from_occupancy(wall_room(), robot_radius=0.3)
    pts = np.array([[1.0, 1.0], [1.0, 3.0], [5.0, 1.0]])
    r = pg.route_through(pts)
    assert r is not None
    assert np.array_equal(r[0], pts[0]) and np.array_equal(r[-1], pts[-1])
    assert np.any(np.all(np.isclose(r, pts[1]), axis=1))


def test_distances_single_dijkstra_call_and_symmetry(monkeypatch: pytest.MonkeyPatch) -> None:
    pg = PlanningGrid.from_occupancy(wall_room(), robot_radius=0.3)
    calls = []
    real = gp.dijkstra

    def counting(*args, **kwargs):
        calls.append(kwargs.get("indices"))
        return real(*args, **kwargs)

    monkeypatch.setattr(gp, "dijkstra", counting)
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(0.5, 5.5, 12), rng.uniform(0.5, 3.5, 12)])
    d = pg.distances(pts, pts[:5])
    assert len(calls) == 1
    d2 = pg.distances(pts[:5], pts)
    assert np.allclose(d, d2.T)
    ap = pg.all_pairs(pts)
    assert np.allclose(ap, ap.T) and np.allclose(np.diag(ap)[np.isfinite(np.diag(ap))], np.diag(ap)[np.isfinite(np.diag(ap))])
    # triangle inequality with Euclidean lower bound
    eu = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    fin = np.isfinite(ap)
    assert np.all(ap[fin] >= eu[fin] - 1e-9)


def test_distance_field_matches_distances() -> None:
    pg = PlanningGrid.from_occupancy(wall_room(), robot_radius=0.3)
    robots = np.array([[1.0, 1.0], [5.0, 3.5]])
    field = pg.distance_field(robots)
    nodes = pg.node_cells[::37]
    xy = pg.cell_to_world(nodes[:, 0], nodes[:, 1])
    d = pg.distances(robots, xy).min(axis=0)
    assert np.allclose(field[nodes[:, 0], nodes[:, 1]], d, atol=2 * pg.max_snap_m * 0 + 0.15)


def test_inflation_respects_radius() -> None:
    pg = PlanningGrid.from_occupancy(corridor(), robot_radius=0.3)
    # every traversable cell centre is >= 0.3 m from the walls at y=0 and y=2
    xy = pg.node_xy()
    assert np.all(xy[:, 1] >= 0.3 - 1e-9) and np.all(xy[:, 1] <= 2.0 - 0.3 + 1e-9)
    with pytest.raises(ValueError):
        PlanningGrid.from_occupancy(corridor(), coarse_resolution=0.07)


def _narrowed_door() -> OccupancyGrid:
    """Two rooms joined by a doorway the map has narrowed to 0.5 m (y in [1.25, 1.75]): closed for a 0.3 m
    robot once inflated."""
    return make_grid(8, 3, [(0, 0, 8, 3)], box_walls(0, 0, 8, 3) + [(3.95, 0, 4.05, 1.25), (3.95, 1.75, 4.05, 3)])


def test_a_trail_through_a_narrowed_doorway_keeps_it_open() -> None:
    a, b = np.array([[1.0, 1.5]]), np.array([[7.0, 1.5]])
    closed = PlanningGrid.from_occupancy(_narrowed_door(), robot_radius=0.3)
    assert np.isinf(closed.distances(a, b)[0, 0])
    # a robot drove through at 0.6 m/s, reporting about once a second
    trail = np.column_stack([np.arange(2.0, 6.01, 0.6), np.full(7, 1.5)])
    opened = PlanningGrid.from_occupancy(_narrowed_door(), robot_radius=0.3, trail=densify_trail(trail, 0.05))
    assert opened.distances(a, b)[0, 0] == pytest.approx(6.0, abs=0.3)
    route = opened.route(a[0], b[0])
    assert route is not None and np.all(np.abs(route[:, 1] - 1.5) < 0.5)


def test_trail_rows_far_apart_or_of_other_robots_are_not_joined() -> None:
    across = np.array([[3.7, 1.5], [np.nan, np.nan], [4.3, 1.5]])  # two robots either side of the door
    pg = PlanningGrid.from_occupancy(_narrowed_door(), robot_radius=0.3, trail=densify_trail(across, 0.05))
    assert np.isinf(pg.distances(np.array([[1.0, 1.5]]), np.array([[7.0, 1.5]]))[0, 0])
    jump = np.array([[2.0, 1.5], [6.0, 1.5]])  # 4 m in one step: a jump, not a drive
    pg = PlanningGrid.from_occupancy(_narrowed_door(), robot_radius=0.3, trail=densify_trail(jump, 0.05))
    assert np.isinf(pg.distances(np.array([[1.0, 1.5]]), np.array([[7.0, 1.5]]))[0, 0])


def test_a_robot_in_a_pocket_the_trail_left_snaps_out_of_it() -> None:
    """A trail cell inside an inflated corner, joined to the traversable room only diagonally (corner cutting
    is no edge), was a one-cell island: a robot standing on it had no route anywhere and idled for the rest
    of a mission. Points snap out of such pockets to the nearest cell of a real component."""
    grid = make_grid(6, 6, [(0, 0, 6, 6)], box_walls(0, 0, 6, 6))
    plain = PlanningGrid.from_occupancy(grid, robot_radius=0.3)
    corner = plain.node_cells[np.lexsort((plain.node_cells[:, 1], plain.node_cells[:, 0]))[0]]  # lowest-left node
    pocket = plain.cell_to_world(np.array([corner[0] - 1]), np.array([corner[1] - 1]))  # its diagonal neighbour
    assert not plain.is_traversable(pocket)[0]
    pg = PlanningGrid.from_occupancy(grid, robot_radius=0.3, trail=pocket)
    assert pg.is_traversable(pocket)[0]  # the trail made it traversable: a one-cell component
    centre = np.array([[3.0, 3.0]])
    d = pg.distances(pocket, centre)[0, 0]
    assert np.isfinite(d) and d == pytest.approx(np.hypot(*(centre[0] - pocket[0])), abs=0.3)
    route = pg.route(pocket[0], centre[0])
    assert route is not None and np.hypot(*(route[0] - pocket[0])) < 0.2  # it starts next to the robot
    inside = np.array([[1.0, 1.0], [5.0, 4.0]])
    assert np.allclose(pg.distances(inside, inside), plain.distances(inside, inside))  # the room: unchanged



def _diagonal_corridor(width: float) -> OccupancyGrid:
    """A 45 degree corridor ``width`` m wide (across) from (0, 0) to (8, 8), walls on both sides."""
    g = OccupancyGrid(resolution=RES, extent_m=14.0, center_xy=(4.0, 4.0))
    c = cell_centres(g)
    inside = (c[..., 0] > 0) & (c[..., 0] < 8) & (c[..., 1] > 0) & (c[..., 1] < 8)
    st = np.full(g.shape, UNKNOWN, dtype=np.int8)
    st[inside] = OCCUPIED
    st[inside & (np.abs(c[..., 1] - c[..., 0]) <= width / 2 * np.sqrt(2))] = FREE
    g.set_states(st)
    return g


def test_cutting_corners_opens_a_bent_corridor_a_robot_fits_through() -> None:
    a, b = np.array([1.5, 1.5]), np.array([6.5, 6.5])
    g = _diagonal_corridor(0.7)  # 0.1 m of room for a 0.6 m robot; its cells touch only at corners
    strict = PlanningGrid.from_occupancy(g, robot_radius=0.3)
    cut = PlanningGrid.from_occupancy(g, robot_radius=0.3, cut_corners=True)
    assert strict.n_nodes == cut.n_nodes > 0 and np.array_equal(strict.traversable, cut.traversable)
    assert strict.route(a, b) is None
    route = cut.route(a, b)
    assert route is not None and route[0] == pytest.approx(a) and route[-1] == pytest.approx(b)
    # the cut steps cost CORNER_CUT_COST times their length: finite, and far more than the straight line
    d = float(cut.distances(a[None], b[None])[0, 0])
    assert 0.9 * gp.CORNER_CUT_COST * np.hypot(5.0, 5.0) < d < np.inf
    assert np.isfinite(cut.cost_matrix(np.stack([a, b]), coarse_factor=2)).all()
    # a corridor narrower than the robot stays shut
    assert PlanningGrid.from_occupancy(_diagonal_corridor(0.55), robot_radius=0.3, cut_corners=True).route(a, b) is None


def test_cutting_corners_leaves_routes_that_need_no_cut_as_they_were() -> None:
    g = make_grid(8, 3, [(0, 0, 8, 3)], box_walls(0, 0, 8, 3) + [(3.95, 0, 4.05, 1.0), (3.95, 2.0, 4.05, 3)])
    for grid, pts in ((wall_room(), [[1.0, 1.0], [5.0, 1.0], [3.0, 3.5], [0.5, 3.5]]),
                      (g, [[1.0, 1.5], [7.0, 1.5], [2.0, 0.5], [6.0, 2.5]])):
        xy = np.array(pts)
        strict = PlanningGrid.from_occupancy(grid, robot_radius=0.3)
        cut = PlanningGrid.from_occupancy(grid, robot_radius=0.3, cut_corners=True)
        assert cut.graph.nnz > strict.graph.nnz  # corner cuts at the walls' ends, unused here
        np.testing.assert_allclose(cut.all_pairs(xy), strict.all_pairs(xy))
        np.testing.assert_allclose(cut.cost_matrix(xy, coarse_factor=2), strict.cost_matrix(xy, coarse_factor=2))
        for i in range(1, len(xy)):
            np.testing.assert_allclose(cut.route(xy[0], xy[i]), strict.route(xy[0], xy[i]))
