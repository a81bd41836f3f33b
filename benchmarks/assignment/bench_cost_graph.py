"""Cost-graph timing: ``PlanningGrid.cost_matrix`` vs the exact ``all_pairs`` on a 30 m x 20 m map at 0.1 m.

    python benchmarks/assignment/bench_cost_graph.py [--repeat 3]

The map is a 30 m x 20 m flat (0.1 m planning grid, ~56k nodes) split into 5 x 4 rooms by 0.1 m walls
with 1 m doors. For 4 robots + 8 tasks, 4 + 60 and 16 + 400 random points it prints the median time of
``cost_matrix`` (default settings: exact while unique nodes x graph nodes <= 2.5e5, else auto coarse factor),
its error against the exact matrix, and the exact ``all_pairs`` time (only timed up to 64 points; the
416-point figure is extrapolated from the per-source time).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from center.mapping import FREE, OCCUPIED, OccupancyGrid
from center.planning import PlanningGrid


def rooms_map(width: float = 30.0, height: float = 20.0, res: float = 0.1) -> OccupancyGrid:
    g = OccupancyGrid(resolution=res, extent_m=max(width, height) + 2.0, center_xy=(width / 2, height / 2))
    h, w = g.shape
    yy, xx = np.mgrid[0:h, 0:w]
    c = g.cell_to_world(yy, xx)
    x, y = c[..., 0], c[..., 1]
    st = np.full((h, w), FREE, dtype=np.int8)
    st[(x < 0) | (x > width) | (y < 0) | (y > height)] = OCCUPIED
    for wx in np.arange(6.0, width, 6.0):  # vertical walls, one door per room
        for y0 in np.arange(0.0, height, 5.0):
            st[(x >= wx) & (x < wx + 0.1) & (y >= y0) & (y < y0 + 5.0) & ~((y >= y0 + 2.0) & (y < y0 + 3.0))] = OCCUPIED
    for wy in np.arange(5.0, height, 5.0):
        for x0 in np.arange(0.0, width, 6.0):
            st[(y >= wy) & (y < wy + 0.1) & (x >= x0) & (x < x0 + 6.0) & ~((x >= x0 + 2.5) & (x < x0 + 3.5))] = OCCUPIED
    g.set_states(st)
    return g


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    grid = PlanningGrid.from_occupancy(rooms_map(), robot_radius=0.3, coarse_resolution=0.1)
    print(f"map 30 m x 20 m, 0.1 m planning grid, {grid.n_nodes} nodes")
    print("| robots + tasks | cost_matrix ms (median) | path | median / p95 rel. error | exact all_pairs ms |")
    print("|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    for n in (12, 64, 416):
        pts = grid.node_xy(rng.choice(grid.n_nodes, size=n, replace=False))
        grid._coarse_cache.clear()
        grid.cost_matrix(pts)  # first call also builds the coarse graph (one-off per map snapshot)
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            c = grid.cost_matrix(pts)
            times.append(time.perf_counter() - t)
        n_unique = np.unique(grid.snap(pts)).size
        if n <= 64:
            t = time.perf_counter()
            exact = grid.all_pairs(pts)
            t_exact = f"{1000 * (time.perf_counter() - t):.0f}"
        else:
            sub = rng.choice(n, size=16, replace=False)
            t = time.perf_counter()
            grid.distances(pts[sub], pts)
            per = (time.perf_counter() - t) / 16
            t_exact = f"~{1000 * per * n_unique:.0f} (extrapolated)"
            exact = None
        if exact is None:  # check the error on 16 rows only
            rows = grid.distances(pts[sub], pts)
            fin = np.isfinite(rows) & (rows > 0)
            rel = np.abs(c[sub][fin] - rows[fin]) / rows[fin]
        else:
            fin = np.isfinite(exact) & ~np.eye(n, dtype=bool)
            rel = np.abs(c[fin] - exact[fin]) / exact[fin]
        path = "exact" if n_unique <= 4 or n_unique * grid.n_nodes <= 2.5e5 else "coarse"
        print(f"| {n - (4 if n < 400 else 16)} tasks + {4 if n < 400 else 16} robots | {1000 * np.median(times):.0f} | "
              f"{path} | {100 * np.median(rel):.1f} % / {100 * np.percentile(rel, 95):.1f} % | {t_exact} |", flush=True)


if __name__ == "__main__":
    main()
