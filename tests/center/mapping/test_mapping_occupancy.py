"""OccupancyGrid: lidar/points fusion, robot exclusion, wall persistence, persistence."""

from __future__ import annotations

import numpy as np
import pytest

from center.mapping import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, OccupancyParams


def walls_two_rooms() -> np.ndarray:
    """Rows (x0, y0, x1, y1).  Room A = [0,4]x[0,3], room B = [4,8]x[0,3], closed wall at x=4."""
    return np.array(
        [
            [0, 0, 8, 0],
            [0, 3, 8, 3],
            [0, 0, 0, 3],
            [8, 0, 8, 3],
            [4, 0, 4, 3],
        ],
        dtype=float,
    )


def cast(walls: np.ndarray, x: float, y: float, angles: np.ndarray, max_range: float) -> np.ndarray:
    """Analytic 2D lidar: range to the nearest wall segment, inf if none within max_range."""
    d = np.stack([np.cos(angles), np.sin(angles)], axis=-1)  # (n,2)
    p = walls[:, :2]
    e = walls[:, 2:] - walls[:, :2]  # (m,2)
    q = p[None] - np.array([x, y])[None, None]  # (1,m,2)
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (q[..., 0] * e[None, :, 1] - q[..., 1] * e[None, :, 0]) / den
        u = (q[..., 0] * d[:, None, 1] - q[..., 1] * d[:, None, 0]) / den
    ok = (np.abs(den) > 1e-12) & (t > 1e-9) & (u >= 0) & (u <= 1)
    t = np.where(ok, t, np.inf).min(axis=1)
    return np.where(t <= max_range, t, np.inf)


ANGLES = np.linspace(-np.pi, np.pi, 720, endpoint=False)


def state_at(g: OccupancyGrid, x: float, y: float) -> int:
    iy, ix = g.world_to_cell(np.array([x, y]))
    return int(g.state()[iy, ix])


def scanned_room_a(n_scans: int = 3) -> OccupancyGrid:
    g = OccupancyGrid(resolution=0.05, extent_m=20.0, center_xy=(4.0, 1.5))
    walls = walls_two_rooms()
    for px, py in [(2.0, 1.5), (1.0, 1.0), (3.0, 2.0)][:n_scans]:
        g.integrate_lidar(px, py, 0.0, ANGLES, cast(walls, px, py, ANGLES, 8.0), 8.0)
    return g


def test_lidar_walls_occupied_interior_free_unseen_room_unknown() -> None:
    g = scanned_room_a()
    st = g.state()
    # walls of room A (sample a few points slightly inside the wall lines)
    for x, y in [(2.0, 0.01), (2.0, 3.01), (0.01, 1.5), (4.01, 1.5), (1.0, 3.01)]:
        assert state_at(g, x, y) == OCCUPIED, (x, y)
    # interior of room A free
    iy, ix = g.world_to_cell(np.array([[x, y] for x in np.arange(0.3, 3.8, 0.25) for y in np.arange(0.3, 2.8, 0.25)]))
    assert np.all(st[iy, ix] == FREE)
    # room B never seen
    iy, ix = g.world_to_cell(np.array([[x, y] for x in np.arange(4.3, 7.8, 0.25) for y in np.arange(0.3, 2.8, 0.25)]))
    assert np.all(st[iy, ix] == UNKNOWN)
    assert 10.0 < g.known_free_area_m2() <= 12.0
    bbox = g.known_bbox()
    assert bbox is not None
    lo = g.cell_to_world(bbox[0], bbox[2])
    hi = g.cell_to_world(bbox[1] - 1, bbox[3] - 1)
    assert lo[0] == pytest.approx(0.0, abs=0.1) and lo[1] == pytest.approx(0.0, abs=0.1)
    assert hi[0] == pytest.approx(4.0, abs=0.1) and hi[1] == pytest.approx(3.0, abs=0.1)


def test_max_range_beams_carve_free_without_hit() -> None:
    g = OccupancyGrid(resolution=0.05, extent_m=20.0)
    angles = np.array([0.0, np.pi / 2])
    g.integrate_lidar(0.0, 0.0, 0.0, angles, np.array([np.inf, 10.0]), max_range=3.0)
    st = g.state()
    iy, ix = g.world_to_cell(np.array([[1.0, 0.0], [2.9, 0.0], [0.0, 2.9]]))
    assert np.all(st[iy, ix] == FREE)
    assert not np.any(st == OCCUPIED)
    assert state_at(g, 3.2, 0.0) == UNKNOWN


def test_excluded_disc_robot_not_mapped() -> None:
    walls = walls_two_rooms()
    other = np.array([3.0, 1.5, 0.3])
    # ranges hit a disc obstacle (other robot) where it is in front of the wall
    g = OccupancyGrid(resolution=0.05, extent_m=20.0, center_xy=(4.0, 1.5))
    x, y = 1.0, 1.5
    r = cast(walls, x, y, ANGLES, 8.0)
    # analytic disc intersection
    dx, dy = np.cos(ANGLES), np.sin(ANGLES)
    fx, fy = x - other[0], y - other[1]
    b = dx * fx + dy * fy
    c = fx * fx + fy * fy - other[2] ** 2
    disc_t = -b - np.sqrt(np.maximum(b * b - c, 0))
    hits_disc = (b * b - c > 0) & (disc_t > 0)
    r = np.where(hits_disc & (disc_t < r), disc_t, r)
    assert hits_disc.sum() > 10
    before = g.logodds.copy()
    g.integrate_lidar(x, y, 0.0, ANGLES, r, 8.0, exclude_discs=other[None])
    st = g.state()
    yy, xx = np.mgrid[0 : st.shape[0], 0 : st.shape[1]]
    c_xy = g.cell_to_world(yy, xx)
    inside = np.hypot(c_xy[..., 0] - other[0], c_xy[..., 1] - other[1]) <= other[2]
    assert not np.any(st[inside] == OCCUPIED)
    assert np.array_equal(g.logodds[inside], before[inside])  # nothing changes inside the disc
    # free space up to the robot was carved
    assert state_at(g, 2.0, 1.5) == FREE
    # without exclusion the robot would have been mapped
    g2 = OccupancyGrid(resolution=0.05, extent_m=20.0, center_xy=(4.0, 1.5))
    g2.integrate_lidar(x, y, 0.0, ANGLES, r, 8.0)
    assert np.any(g2.state()[inside] == OCCUPIED)


def test_points_floor_vs_obstacle_band() -> None:
    g = OccupancyGrid(resolution=0.05, extent_m=20.0)
    sensor = np.array([0.0, 0.0, 1.2])
    xs = np.linspace(0.5, 2.0, 40)
    floor = np.stack([xs, np.zeros_like(xs), np.zeros_like(xs)], axis=-1)
    box = np.array([[2.5, 0.0, 0.5], [2.5, 0.02, 0.3]])  # obstacle band
    lamp = np.array([[1.0, 1.0, 1.8]])  # above obstacle band: ignored
    gap = np.array([[0.0, 1.5, 0.065]])  # between bands: ignored
    g.integrate_points(sensor, np.concatenate([floor, box, lamp, gap]))
    assert state_at(g, 2.5, 0.0) == OCCUPIED
    assert state_at(g, 1.0, 0.0) == FREE
    assert state_at(g, 2.0, 0.0) == FREE  # floor end point itself is free
    assert state_at(g, 2.3, 0.0) == FREE  # carved toward the obstacle
    assert state_at(g, 1.0, 1.0) == UNKNOWN
    assert state_at(g, 0.0, 1.5) == UNKNOWN


def test_points_excluded_disc_and_large_frame_subsampling() -> None:
    g = OccupancyGrid(resolution=0.05, extent_m=20.0, params=OccupancyParams(max_points=5000))
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(1.9, 2.1, 50_000), rng.uniform(-0.1, 0.1, 50_000), rng.uniform(0.2, 0.9, 50_000)])
    g.integrate_points(np.array([0.0, 0.0, 1.0]), pts, exclude_discs=np.array([[2.0, 0.0, 0.35]]))
    assert not np.any(g.state() == OCCUPIED)
    assert state_at(g, 1.0, 0.0) == FREE


@pytest.mark.parametrize("wall_y", [1.02, 1.045])
def test_repeated_grazing_does_not_erase_wall(wall_y: float) -> None:
    """A robot driving along a wall (off-grid wall line) sees it at grazing angles many times."""
    g = OccupancyGrid(resolution=0.05, extent_m=20.0)
    wall = np.array([[-6.0, wall_y, 6.0, wall_y]])
    for step in range(60):
        x = -3.0 + 0.1 * step
        for y in (0.5, 0.7, 0.85):
            g.integrate_lidar(x, y, 0.0, ANGLES, cast(wall, x, y, ANGLES, 8.0), 8.0)
    st = g.state()
    iy, _ = g.world_to_cell(np.array([0.0, wall_y]))
    xs = np.arange(-2.0, 2.0, 0.05)
    _, ixs = g.world_to_cell(np.stack([xs, np.full_like(xs, wall_y)], axis=-1))
    assert np.all(st[iy, ixs] == OCCUPIED)
    # and free space right below the wall is free
    iyb, _ = g.world_to_cell(np.array([0.0, 0.9]))
    assert np.all(st[iyb, ixs] == FREE)


def test_spurious_obstacle_is_cleared_by_passing_rays() -> None:
    g = OccupancyGrid(resolution=0.05, extent_m=20.0)
    iy, ix = g.world_to_cell(np.array([1.0, 0.0]))
    g.logodds[iy, ix] = 2.0
    for _ in range(10):
        g.integrate_lidar(0.0, 0.0, 0.0, np.array([0.0]), np.array([np.inf]), 3.0)
    assert g.state()[iy, ix] == FREE


def test_hits_win_within_one_scan() -> None:
    g = OccupancyGrid(resolution=0.05, extent_m=20.0)
    # beam 0 ends at (1.0, 0.0); beam 1 passes through the same cell and continues
    g.integrate_lidar(0.0, 0.0, 0.0, np.array([0.0, 0.0]), np.array([1.01, 2.0]), 5.0)
    assert state_at(g, 1.01, 0.0) == OCCUPIED


def test_copy_arrays_rgb_roundtrip() -> None:
    g = scanned_room_a(1)
    h = g.copy()
    g.integrate_lidar(2.0, 1.5, 0.0, ANGLES, np.full(ANGLES.size, np.inf), 8.0)
    assert not np.array_equal(g.logodds, h.logodds)
    r = OccupancyGrid.from_arrays(h.to_arrays())
    assert np.array_equal(r.logodds, h.logodds)
    assert r.known_bbox() == h.known_bbox()
    assert r.origin_x == h.origin_x and r.params == h.params
    img = h.to_rgb(h.known_bbox())
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    st = h.state(h.known_bbox())
    # flipped rows: image row 0 = highest y
    assert np.array_equal(img[0, :, 0] == 0, st[-1] == OCCUPIED)
    assert set(np.unique(img)) <= {0, 128, 255}


def test_world_cell_convention() -> None:
    g = OccupancyGrid(resolution=0.1, extent_m=10.0, center_xy=(1.0, 2.0))
    assert g.origin_x == pytest.approx(-4.0) and g.origin_y == pytest.approx(-3.0)
    iy, ix = g.world_to_cell(np.array([-4.0 + 0.15, -3.0 + 0.35]))
    assert (int(iy), int(ix)) == (3, 1)
    c = g.cell_to_world(iy, ix)
    assert c == pytest.approx([-4.0 + 0.15, -3.0 + 0.35])


def test_params_validate() -> None:
    with pytest.raises(ValueError):
        OccupancyParams(l_hit=0.3, l_miss=-0.4)
    with pytest.raises(ValueError):
        OccupancyParams(occupied_threshold=5.0)
    with pytest.raises(ValueError):
        OccupancyGrid(resolution=0.0)


def test_disc_test_is_the_brute_force_one() -> None:
    """The per-disc test with its x prefilter marks exactly the points the all-pairs test marks, points on
    a disc's rim included."""
    from center.mapping.occupancy import _in_discs

    rng = np.random.default_rng(3)
    discs = np.array([[1.0, 2.0, 0.8], [1.5, 2.2, 0.5], [-4.0, 4.0, 0.0], [3.0, -1.0, 0.75]])
    x, y = rng.uniform(-6, 6, 20_000), rng.uniform(-6, 6, 20_000)
    angle = rng.uniform(0, 2 * np.pi, 500)
    x = np.concatenate([x, 1.0 + 0.8 * np.cos(angle), [-4.0, 3.75, 3.0]])  # on the rims, and a zero disc's centre
    y = np.concatenate([y, 2.0 + 0.8 * np.sin(angle), [4.0, -1.0, -0.25]])
    dx, dy = x[:, None] - discs[None, :, 0], y[:, None] - discs[None, :, 1]
    want = np.any(dx * dx + dy * dy <= discs[None, :, 2] ** 2, axis=1)
    got = _in_discs(x, y, discs)
    assert np.array_equal(got, want) and 0 < got.sum() < len(x)
    assert not _in_discs(x, y, np.empty((0, 3))).any()
