"""Timing and gain of the end-game re-assignment (``center/core/rebalance.py``) on random work left.

Each instance: robots and tasks uniform on a 25 m x 25 m floor (straight-line metres), half the tasks
reconstruction views, each robot busy for 0-30 s first, the tasks queued on robots at random (the task-flow's
worst case) or all on one robot. Prints the solve time and the estimated finish before and after, for the
local search with run exchanges (the default) and with single-task moves only, side by side on the same
instances.
Run: ``python benchmarks/assignment/bench_rebalance.py [--reps N]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from center.core.rebalance import Legs, TailProblem, solve_tail

LEGS = Legs(explorer_speed=0.6, reconstructor_speed=0.2, switch_s=5.0, approach_m=1.5)


def instance(rng: np.random.Generator, robots: int, tasks: int, one_queue: bool) -> TailProblem:
    nodes = rng.uniform(0.0, 25.0, (robots + tasks, 2))
    cost = np.linalg.norm(nodes[:, None] - nodes[None, :], axis=2)
    owners = np.zeros(tasks, dtype=int) if one_queue else rng.integers(0, robots, tasks)
    recon = rng.random(tasks) < 0.5
    return TailProblem(cost, rng.uniform(0.0, 30.0, robots), rng.random(robots) < 0.5, recon,
                       np.where(recon, 10.0, 5.0), [[int(j) for j in np.flatnonzero(owners == i)] for i in range(robots)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    print("| robots | tasks | queued | solve ms (median, max) | finish before s | after s | after / before "
          "| single moves only: ms (median, max) | after s | after / before |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for robots, tasks in ((4, 8), (4, 16), (4, 32), (8, 32), (16, 32)):
        for one_queue in (False, True):
            times = {3: [], 0: []}
            after = {3: [], 0: []}
            before = []
            for _ in range(args.reps):
                problem = instance(rng, robots, tasks, one_queue)
                for segment in (3, 0):
                    t0 = time.perf_counter()
                    b, a = solve_tail(problem, LEGS, max_segment=segment)
                    times[segment].append((time.perf_counter() - t0) * 1000.0)
                    after[segment].append(a.makespan)
                before.append(b.makespan)
            cells = [f"{np.median(times[s]):.0f}, {max(times[s]):.0f} | {np.mean(after[s]):.0f} | "
                     f"{np.mean(np.array(after[s]) / np.array(before)):.2f}" for s in (3, 0)]
            print(f"| {robots} | {tasks} | {'one robot' if one_queue else 'at random'} | {cells[0].split(' | ')[0]} | "
                  f"{np.mean(before):.0f} | {' | '.join(cells[0].split(' | ')[1:])} | {cells[1]} |")


if __name__ == "__main__":
    main()
