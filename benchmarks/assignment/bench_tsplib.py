"""TSPLIB comparison: cost, gap to optimal and time per instance for each TSP solver.

    python benchmarks/assignment/bench_tsplib.py [--budget 0.05] [--data /work/shared/benchdata]

Solvers: ours (``center.assignment.tsp``), fast-tsp, elkai (LKH; non-commercial licence, benchmark
only) and OR-Tools routing (GLS), each given the same time budget where it takes one.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from _ortools import ortools_routes  # noqa: I001

from center.assignment.instances import read_tsplib, tsp_tour_cost
from center.assignment.tsp import TSPParams, solve_tsp

OPT = {"eil51": 426, "berlin52": 7542, "st70": 675, "eil76": 538, "rat99": 1211, "kroA100": 21282,
       "ch150": 6528, "a280": 2579}


def ours(cost: np.ndarray, budget: float) -> list[int]:
    # default budget scaling: ``budget`` for n <= 100, (n / 100) ** 2 times more beyond
    return solve_tsp(cost, params=TSPParams(time_limit_s=budget, max_kicks=10**9), rng=np.random.default_rng(0)).order


def fast(cost: np.ndarray, budget: float) -> list[int] | None:
    try:
        import fast_tsp
    except ImportError:
        return None
    return list(fast_tsp.find_tour(cost.astype(int).tolist(), duration_seconds=budget))


def lkh(cost: np.ndarray, budget: float) -> list[int] | None:
    try:
        import elkai
    except ImportError:
        return None
    tour = elkai.DistanceMatrix(cost.astype(int).tolist()).solve_tsp(runs=1)
    return tour[:-1] if tour[0] == tour[-1] else tour


def ortools(cost: np.ndarray, budget: float) -> list[int] | None:
    routes = ortools_routes(cost, [0], [0], budget)
    return None if routes is None else routes[0][:-1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--budget", type=float, default=0.04)
    ap.add_argument("--data", type=Path, default=Path("/work/shared/benchdata"))
    args = ap.parse_args()
    solvers = {"ours": ours, "fast-tsp": fast, "elkai(LKH)": lkh, "ortools": ortools}
    print("| instance | n | opt | " + " | ".join(f"{s} cost / gap / ms" for s in solvers) + " |")
    print("|---|---|---|" + "---|" * len(solvers))
    gaps: dict[str, list[float]] = {s: [] for s in solvers}
    for name, opt in OPT.items():
        inst = read_tsplib(args.data / "tsplib" / f"{name}.tsp")
        cells = []
        for s, fn in solvers.items():
            t = time.perf_counter()
            tour = fn(inst.cost, args.budget)
            dt = (time.perf_counter() - t) * 1000
            if tour is None:
                cells.append("n/a")
                continue
            assert sorted(tour) == list(range(inst.cost.shape[0]))
            c = tsp_tour_cost(inst.cost, tour)
            g = 100 * (c - opt) / opt
            gaps[s].append(g)
            cells.append(f"{c} / {g:.2f} % / {dt:.0f}")
        print(f"| {name} | {inst.cost.shape[0]} | {opt} | " + " | ".join(cells) + " |")
    print("| mean gap | | | " + " | ".join(f"{np.mean(v):.2f} %" if v else "n/a" for v in gaps.values()) + " |")


if __name__ == "__main__":
    main()
