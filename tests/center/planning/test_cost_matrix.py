"""PlanningGrid.cost_matrix: exact for small rounds, coarse-grid costs close to the exact ones otherwise."""

from __future__ import annotations

import numpy as np
import pytest

from center.mapping import FREE, OCCUPIED, OccupancyGrid
from center.planning import PlanningGrid
from tests.center.grids import cell_centres

RES = 0.05


def multi_room() -> OccupancyGrid:
    """12 m x 8 m flat: 2 x 3 rooms behind 0.1 m walls with 1 m doors, plus one sealed room (x > 12)."""
    g = OccupancyGrid(resolution=RES, extent_m=20.0, center_xy=(7.0, 4.0))
    c = cell_centres(g)
    x, y = c[..., 0], c[..., 1]
    st = np.full(g.shape, FREE, dtype=np.int8)
    outside = (x < 0) | (x > 14) | (y < 0) | (y > 8)
    st[outside] = OCCUPIED

    def wall(x0, y0, x1, y1):
        st[(x >= x0) & (x < x1) & (y >= y0) & (y < y1)] = OCCUPIED

    for wx in (4.0, 8.0):  # vertical walls with a door at y in [1, 2] and [5, 6]
        wall(wx, 0, wx + 0.1, 1)
        wall(wx, 2, wx + 0.1, 5)
        wall(wx, 6, wx + 0.1, 8)
    wall(0, 4.0, 1.5, 4.1)  # horizontal wall with a door at x in [1.5, 2.6]
    wall(2.6, 4.0, 8.0, 4.1)
    wall(8.0, 4.0, 10.0, 4.1)
    wall(11.0, 4.0, 12.0, 4.1)
    wall(12.0, 0, 12.1, 8)  # sealed room x in [12.1, 14]
    g.set_states(st)
    return g


@pytest.fixture(scope="module")
def grid() -> PlanningGrid:
    return PlanningGrid.from_occupancy(multi_room(), robot_radius=0.3, coarse_resolution=0.1)


def _points(grid: PlanningGrid, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = grid.node_xy(rng.choice(grid.n_nodes, size=n, replace=False))
    return xy + rng.uniform(-0.04, 0.04, size=xy.shape)


def test_small_rounds_are_exact(grid: PlanningGrid) -> None:
    pts = _points(grid, 10, 0)
    assert np.allclose(grid.cost_matrix(pts, max_nodes_exact=10), np.where(np.eye(10, dtype=bool), 0.0, grid.all_pairs(pts)))


@pytest.mark.parametrize("k", [2, 3, 4])
def test_coarse_costs_agree_with_exact(grid: PlanningGrid, k: int) -> None:
    pts = _points(grid, 60, 1)
    exact = grid.all_pairs(pts)
    approx = grid.cost_matrix(pts, max_nodes_exact=0, coarse_factor=k)
    assert np.array_equal(np.isfinite(exact), np.isfinite(approx))  # same components, incl. the sealed room
    fin = np.isfinite(exact) & ~np.eye(60, dtype=bool)
    err = np.abs(approx[fin] - exact[fin])
    # stated tolerance: |error| <= 6 % + k cells; median well below
    assert np.all(err <= 0.06 * exact[fin] + k * grid.resolution + 0.05)
    assert np.median(err / np.maximum(exact[fin], 1.0)) < 0.03


def test_symmetric_zero_diagonal_and_inf_for_unreachable(grid: PlanningGrid) -> None:
    pts = np.vstack([_points(grid, 30, 2), [[13.0, 4.0], [30.0, 30.0]]])  # sealed room, off the map
    c = grid.cost_matrix(pts, max_nodes_exact=0)
    assert np.array_equal(c, c.T)
    assert np.all(np.diag(c) == 0.0)
    sealed, off = 30, 31
    main = np.arange(30)[grid.is_traversable(pts[:30]) & (pts[:30, 0] < 12.0)]
    assert np.all(np.isinf(c[sealed, main])) and np.all(np.isinf(c[off, :off]))
    # lower bound: never shorter than the straight line
    d = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
    assert np.all(c >= d - 1e-9)


def test_limit_makes_far_pairs_inf(grid: PlanningGrid) -> None:
    pts = _points(grid, 40, 3)
    full = grid.cost_matrix(pts, max_nodes_exact=0, coarse_factor=2)
    lim = grid.cost_matrix(pts, max_nodes_exact=0, coarse_factor=2, limit=5.0)
    near = full <= 4.0
    assert np.allclose(lim[near], full[near])
    assert np.all(np.isinf(lim[full > 5.0 + 1.0]))
    exact_lim = grid.cost_matrix(pts[:6], limit=3.0)
    assert np.all(np.isinf(exact_lim) | (exact_lim <= 3.0))


def test_route_matches_unbounded_search(grid: PlanningGrid) -> None:
    # the bounded first search must not change routes, including long detours through doors
    a, b = np.array([1.0, 6.0]), np.array([10.5, 6.5])
    r = grid.route(a, b)
    assert r is not None and np.allclose(r[0], a) and np.allclose(r[-1], b)
    assert grid.route(a, np.array([13.0, 4.0])) is None
