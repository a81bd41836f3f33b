"""Barreto MDMTSP comparison: ours vs OR-Tools routing (GLS) at the same time budget.

    python benchmarks/assignment/bench_barreto.py [--budget 1.0] [--data /work/shared/benchdata]

Cost = sum over edges of round(100 · euclidean); gap to the LKH-3 best-known cost in the tour names.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from _ortools import ortools_routes  # noqa: I001

from center.assignment.instances import mdmtsp_tours_cost, read_barreto_dat
from center.assignment.mdmtsp_standard import StandardMDMTSPParams, solve_standard_mdmtsp


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--budget", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--data", type=Path, default=Path("/work/shared/benchdata"))
    args = ap.parse_args()
    print("| instance | n | D | best-known | ours cost / gap / s | OR-Tools cost / gap / s |")
    print("|---|---|---|---|---|---|")
    g_ours, g_ort, worse = [], [], 0
    for f in sorted((args.data / "mdmtsp/DAT/Barreto").glob("*.dat")):
        bk = int(next((args.data / "mdmtsp/TOURS/Barreto").glob(f"{f.stem}.*.tour")).name.split(".")[1])
        inst = read_barreto_dat(f)
        d = inst.n_depots
        t = time.perf_counter()
        sol = solve_standard_mdmtsp(inst.cost, d, StandardMDMTSPParams(time_limit_s=args.budget),
                                    np.random.default_rng(args.seed))
        t_ours = time.perf_counter() - t
        c_ours = mdmtsp_tours_cost(inst.cost, [[k, *r] for k, r in enumerate(sol.routes)])
        t = time.perf_counter()
        routes = ortools_routes(inst.cost, list(range(d)), list(range(d)), args.budget)
        t_ort = time.perf_counter() - t
        if routes is None:
            ort = "n/a"
        else:
            c_ort = mdmtsp_tours_cost(inst.cost, [r[:-1] for r in routes])
            g_ort.append(100 * (c_ort - bk) / bk)
            worse += c_ours > c_ort
            ort = f"{c_ort} / {g_ort[-1]:.2f} % / {t_ort:.2f}"
        g_ours.append(100 * (c_ours - bk) / bk)
        print(f"| {f.stem} | {len(inst.customers)} | {d} | {bk} | {c_ours} / {g_ours[-1]:.2f} % / {t_ours:.2f} | {ort} |")
    print(f"| mean gap | | | | {np.mean(g_ours):.2f} % | " + (f"{np.mean(g_ort):.2f} % |" if g_ort else "n/a |"))
    print(f"\nours worse than OR-Tools on {worse} of {len(g_ours)} instances")


if __name__ == "__main__":
    main()
