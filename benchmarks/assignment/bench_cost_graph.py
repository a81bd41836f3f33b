"""Cost-graph timing: Dijkstra for 16 robots + 400 tasks on a 30 m x 20 m free map at 0.1 m.

    python benchmarks/assignment/bench_cost_graph.py

Times what ``PlanningGrid.all_pairs`` spends (one scipy Dijkstra per unique source over the 8-connected
grid graph) on an obstacle-free 300 x 200 grid, plus the same at 0.2 m for comparison.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.sparse.csgraph import dijkstra

from center.planning.grid_paths import _build_graph


def main() -> None:
    rng = np.random.default_rng(0)
    for res in (0.1, 0.2):
        h, w = int(round(20 / res)), int(round(30 / res))
        trav = np.ones((h, w), dtype=bool)
        _, cells, graph = _build_graph(trav, res)
        src = rng.choice(cells.shape[0], size=416, replace=False)
        t = time.perf_counter()
        dijkstra(graph, indices=src[:32])
        per = (time.perf_counter() - t) / 32
        print(f"res {res} m: {cells.shape[0]} nodes, {1000 * per:.1f} ms per source, "
              f"416 sources ~ {416 * per:.2f} s")


if __name__ == "__main__":
    main()
