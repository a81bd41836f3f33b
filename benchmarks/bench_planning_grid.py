"""Timing of the center's mapping / planning / exploration hot paths.

Synthetic ~25 m x 12 m multi-room scene (walls + furniture boxes) explored along a
robot path with analytic lidar; a 320x240 depth frame is ray cast analytically.
Run: ``python benchmarks/bench_planning_grid.py``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from center.generation import ExplorationParams, generate_exploration_tasks
from center.mapping import OccupancyGrid
from center.planning import PlanningGrid


def rect(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    return [[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]]


def scene_walls() -> np.ndarray:
    """25 x 12 m: 3 rooms below a corridor, 2 rooms above, doors 1 m wide, some boxes."""
    w: list[list[float]] = rect(0, 0, 25, 12)
    # corridor y in [5, 7]; lower rooms split at x=8, 16; upper split at x=12
    for x0, x1 in [(0, 2), (3, 10), (11, 18), (19, 25)]:
        w.append([x0, 5, x1, 5])
    for x0, x1 in [(0, 5), (6, 17), (18, 25)]:
        w.append([x0, 7, x1, 7])
    w += [[8, 0, 8, 5], [16, 0, 16, 5], [12, 7, 12, 12]]
    for bx, by in [(4, 2), (12, 2.5), (20, 1.5), (6, 9.5), (18, 9.5), (22, 10)]:
        w += rect(bx, by, bx + 1.0, by + 0.6)
    return np.array(w, dtype=float)


def cast2d(walls: np.ndarray, x: float, y: float, ang: np.ndarray, max_range: float) -> np.ndarray:
    d = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    e = walls[:, 2:] - walls[:, :2]
    q = walls[None, :, :2] - np.array([x, y])[None, None]
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (q[..., 0] * e[None, :, 1] - q[..., 1] * e[None, :, 0]) / den
        u = (q[..., 0] * d[:, None, 1] - q[..., 1] * d[:, None, 0]) / den
    ok = (np.abs(den) > 1e-12) & (t > 1e-9) & (u >= 0) & (u <= 1)
    t = np.where(ok, t, np.inf).min(axis=1)
    return np.where(t <= max_range, t, np.inf)


def depth_frame(walls: np.ndarray, x: float, y: float, yaw: float, h: float = 1.2) -> np.ndarray:
    """320x240 pinhole (58 x 45 deg), pitched 20 deg down; returns world points (N, 3)."""
    W, H = 320, 240
    fx = (W / 2) / np.tan(np.deg2rad(29))
    fy = (H / 2) / np.tan(np.deg2rad(22.5))
    u, v = np.meshgrid(np.arange(W) + 0.5 - W / 2, np.arange(H) + 0.5 - H / 2)
    # camera frame: forward x, left y, up z
    dirs = np.stack([np.ones_like(u), -u / fx, -v / fy], axis=-1).reshape(-1, 3)
    pitch = np.deg2rad(-20)
    cp, sp = np.cos(pitch), np.sin(pitch)
    dz = dirs[:, 0] * sp + dirs[:, 2] * cp
    dxf = dirs[:, 0] * cp - dirs[:, 2] * sp
    cy, sy = np.cos(yaw), np.sin(yaw)
    wx, wy = dxf * cy - dirs[:, 1] * sy, dxf * sy + dirs[:, 1] * cy
    horiz = np.hypot(wx, wy)
    ang = np.arctan2(wy, wx)
    t_wall = cast2d(walls, x, y, ang, 8.0) / horiz  # ray parameter at wall
    with np.errstate(divide="ignore"):
        t_floor = np.where(dz < 0, -h / dz, np.inf)
    t = np.minimum(t_wall, t_floor)
    t = np.where(np.isfinite(t), t, 8.0)
    return np.column_stack([x + wx * t, y + wy * t, h + dz * t])


def timeit(fn: Callable[[], object], repeat: int = 5) -> tuple[float, object]:
    out = fn()
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best * 1e3, out


def main() -> None:
    walls = scene_walls()
    angles = np.linspace(-np.pi, np.pi, 1080, endpoint=False)
    grid = OccupancyGrid(resolution=0.05, extent_m=64.0, center_xy=(12.5, 6.0))
    path = [(1.5, 6.0), (4.0, 6.0), (7.0, 6.0), (10.0, 6.0), (13.0, 6.0), (5.5, 3.0), (10.5, 6.5), (14.0, 3.0)]
    scans = [(px, py, cast2d(walls, px, py, angles, 8.0)) for px, py in path]
    t_scan = []
    for px, py, r in scans:
        t0 = time.perf_counter()
        grid.integrate_lidar(px, py, 0.0, angles, r, 8.0, exclude_discs=np.array([[20.0, 6.0, 0.3]]))
        t_scan.append(time.perf_counter() - t0)
    pts = depth_frame(walls, 10.0, 6.0, 0.3)
    g2 = grid.copy()
    t_pts, _ = timeit(lambda: g2.integrate_points(np.array([10.0, 6.0, 1.2]), pts))
    t_pg, pg = timeit(lambda: PlanningGrid.from_occupancy(grid, robot_radius=0.3, coarse_resolution=0.1))
    assert isinstance(pg, PlanningGrid)
    rng = np.random.default_rng(0)
    nodes = pg.node_xy()
    src = nodes[rng.choice(nodes.shape[0], 30, replace=False)]
    tgt = nodes[rng.choice(nodes.shape[0], 30, replace=False)]
    t_d, _ = timeit(lambda: pg.distances(src, tgt))
    t_d3, _ = timeit(lambda: pg.distances(src[:3], tgt))
    robots = np.array([[10.0, 6.0], [5.5, 3.0], [14.0, 3.0]])
    t_route, _ = timeit(lambda: pg.route(robots[0], np.array([14.0, 3.0])))
    t_exp, res = timeit(lambda: generate_exploration_tasks(grid, pg, robots, ExplorationParams()), repeat=3)
    paper = ExplorationParams(w_gain=0.0, frontier_min_unknown_m2=0.0)  # the paper's score, every pocket
    t_exp0, res0 = timeit(lambda: generate_exploration_tasks(grid, pg, robots, paper), repeat=3)
    bb = grid.known_bbox()
    print(f"scene 25x12 m, known bbox {bb}, known free {grid.known_free_area_m2():.1f} m2")
    print(f"lidar integration (1080 beams, 8 m) : {1e3 * np.median(t_scan):7.2f} ms/scan")
    print(f"points integration (320x240 frame)  : {t_pts:7.2f} ms/frame")
    print(f"PlanningGrid.from_occupancy (0.1 m) : {t_pg:7.2f} ms  ({pg.shape[0]}x{pg.shape[1]} cells, {pg.n_nodes} nodes)")
    print(f"distances() 30 sources x 30 targets : {t_d:7.2f} ms")
    print(f"distances() 3 sources x 30 targets  : {t_d3:7.2f} ms")
    print(f"route() across the map             : {t_route:7.2f} ms")
    print(f"exploration generation             : {t_exp:7.2f} ms  ({len(res.tasks)} tasks, "
          f"{res.frontier_points.shape[0]} frontier pts, {res.candidates.shape[0]} candidates)")
    print(f"  same, paper score, no pocket filter : {t_exp0:7.2f} ms  ({len(res0.tasks)} tasks, "
          f"{res0.frontier_points.shape[0]} frontier pts, {res0.candidates.shape[0]} candidates)")

    # the planning target: 30 m x 20 m at 0.1 m, multi-room, fully known
    big = OccupancyGrid(resolution=0.05, extent_m=64.0, center_xy=(15.0, 10.0))
    h, w = big.shape
    yy, xx = np.mgrid[0:h, 0:w]
    c = big.cell_to_world(yy, xx)
    st = np.zeros((h, w), dtype=np.int8)
    inside = (c[..., 0] > 0) & (c[..., 0] < 30) & (c[..., 1] > 0) & (c[..., 1] < 20)
    st[inside] = 1
    wallm = inside & (((np.abs(c[..., 0] % 6.0) < 0.1) & (np.abs(c[..., 1] % 5.0 - 2.5) > 0.6))
                      | ((np.abs(c[..., 1] % 10.0) < 0.1) & (np.abs(c[..., 0] % 6.0 - 3.0) > 0.6)))
    edge = ~inside & (c[..., 0] > -0.1) & (c[..., 0] < 30.1) & (c[..., 1] > -0.1) & (c[..., 1] < 20.1)
    st[wallm | edge] = 2
    big.set_states(st)
    t_pgb, pgb = timeit(lambda: PlanningGrid.from_occupancy(big), repeat=3)
    assert isinstance(pgb, PlanningGrid)
    nb = pgb.node_xy()
    s30 = nb[rng.choice(nb.shape[0], 30, replace=False)]
    t30 = nb[rng.choice(nb.shape[0], 30, replace=False)]
    t_db, _ = timeit(lambda: pgb.distances(s30, t30), repeat=3)
    t_dbr, _ = timeit(lambda: pgb.distances(s30[:4], t30), repeat=3)
    pgc = PlanningGrid.from_occupancy(big, coarse_resolution=0.2)
    t_dbc, _ = timeit(lambda: pgc.distances(s30, t30), repeat=3)
    print(f"30x20 m map: from_occupancy {t_pgb:.1f} ms ({pgb.n_nodes} nodes); distances 30x30 {t_db:.1f} ms; "
          f"4x30 {t_dbr:.1f} ms; 30x30 at 0.2 m {t_dbc:.1f} ms ({pgc.n_nodes} nodes)")


if __name__ == "__main__":
    main()
