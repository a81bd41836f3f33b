"""Random mission-like assignment rounds: ours (modified MDMTSP) vs OR-Tools vs the greedy baseline.

    python benchmarks/assignment/bench_mission.py [--instances 5]

Per size (robots / tasks, two task kinds, Euclidean costs): E_d (sum of path lengths, m), E_c
(equation 3), makespan (max over robots of path length / mode speed, s), tasks assigned, and solve time
(median over the instances). OR-Tools gets the same mode split as ours' initial one (allowed vehicles
per task), open paths (free end), and our median time as its budget. The energy cutoff is off here
(max_leg_m = inf) so all methods serve every task and the figures compare like with like. "ours" solves
each instance as a synchronous round (``AssignmentProblem.synchronous``: the fleet waits for it), where the
move search after the GMM runs; "ours, no move search" as a task-flow round, where it does not (the GMM's
clusters as they come), side by side.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from _ortools import ortools_routes  # noqa: I001

from center.assignment import GreedyModeAssigner, MDMTSPAssigner, MDMTSPParams
from center.assignment.base import Assignment, AssignmentProblem
from center.assignment.mdmtsp import capacity_energy, initial_modes
from center.assignment.random_problems import random_problem
from protocol import Mode

SIZES = [(4, 20), (4, 60), (8, 150), (16, 400)]


def metrics(p: AssignmentProblem, a: Assignment) -> tuple[float, float, float, int]:
    r = len(p.robots)
    e_d, span = 0.0, 0.0
    counts = np.zeros(r)
    for i, rb in enumerate(p.robots):
        tour = a.tours[rb.id]
        counts[i] = len(tour)
        if not tour:
            continue
        nodes = [i] + [r + t for t in tour]
        length = float(p.cost[nodes[:-1], nodes[1:]].sum())
        e_d += length
        span = max(span, length / rb.speeds[p.tasks[tour[0]].run_mode])
    return e_d, capacity_energy(counts, [rb.remaining for rb in p.robots]), span, int(counts.sum())


def ortools_assign(p: AssignmentProblem, budget: float) -> Assignment | None:
    r, t = len(p.robots), len(p.tasks)
    is_exp = np.array([x.run_mode == Mode.EXPLORER for x in p.tasks])
    flags = initial_modes([rb.mode for rb in p.robots], int(is_exp.sum()), int((~is_exp).sum()),
                          np.random.default_rng(0))
    n = r + t + r  # robots, tasks, one free end node per robot
    c = np.zeros((n, n))
    c[: r + t, : r + t] = np.round(100 * p.cost)
    c[r + t :, :] = 0  # leaving an end node never happens
    c[:, r + t :] = 0  # free end
    allowed = {r + j: [int(v) for v in np.flatnonzero(flags == is_exp[j])] for j in range(t)}
    routes = ortools_routes(c, list(range(r)), list(range(r + t, r + t + r)), budget, allowed)
    if routes is None:
        return None
    return Assignment({rb.id: [v - r for v in routes[i][1:-1]] for i, rb in enumerate(p.robots)})


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--instances", type=int, default=5)
    args = ap.parse_args()
    ours = MDMTSPAssigner(MDMTSPParams(max_leg_m=np.inf))
    greedy = GreedyModeAssigner()
    print("| robots / tasks | method | E_d (m) | E_c | makespan (s) | assigned | time ms (median / p95) |")
    print("|---|---|---|---|---|---|---|")
    for r, t in SIZES:
        rows: dict[str, list[tuple[float, float, float, int, float]]] = {
            "ours": [], "ours, no move search": [], "OR-Tools": [], "greedy": []}
        for s in range(args.instances):
            p = random_problem(np.random.default_rng(1000 * r + s), r, t)  # a task-flow round
            for name, assigner, round_ in (("ours", ours, dataclasses.replace(p, synchronous=True)),
                                           ("ours, no move search", ours, p), ("greedy", greedy, p)):
                t0 = time.perf_counter()
                a = assigner.assign(round_)
                rows[name].append((*metrics(p, a), time.perf_counter() - t0))
            budget = max(0.05, rows["ours"][-1][4])
            t0 = time.perf_counter()
            a = ortools_assign(p, budget)
            if a is not None:
                rows["OR-Tools"].append((*metrics(p, a), time.perf_counter() - t0))
        for name, vals in rows.items():
            if not vals:
                continue
            v = np.array(vals)
            print(f"| {r} / {t} | {name} | {v[:, 0].mean():.1f} | {v[:, 1].mean():.1f} | {v[:, 2].mean():.1f} | "
                  f"{v[:, 3].mean():.0f} | {1000 * np.median(v[:, 4]):.0f} / {1000 * np.percentile(v[:, 4], 95):.0f} |")


if __name__ == "__main__":
    main()
