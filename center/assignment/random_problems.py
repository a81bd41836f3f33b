"""Random mission-like assignment problems, for tests and benchmarks.

Robots and tasks scattered over a rectangular floor; reconstruction tasks bunched around a few
"objects" (as the task generator produces them), exploration tasks spread out. Costs are Euclidean,
or, with ``walls=True``, detoured by a few random walls (distance via a gap, a cheap stand-in for grid
graph distances that keeps the triangle inequality and symmetry).
"""

from __future__ import annotations

import numpy as np

from protocol import Mode, TaskKind

from .base import AssignmentProblem, RobotSlot, TaskSlot

__all__ = ["random_problem"]


def random_problem(
    rng: np.random.Generator,
    n_robots: int,
    n_tasks: int,
    size: tuple[float, float] = (30.0, 20.0),
    rec_fraction: float = 0.4,
    unreachable: int = 0,
) -> AssignmentProblem:
    """A random problem; ``unreachable`` tasks get inf cost to everything (they must be dropped)."""
    w, h = size
    robots = []
    for i in range(n_robots):
        mode = Mode.EXPLORER if rng.random() < 0.5 else Mode.RECONSTRUCTOR
        robots.append(RobotSlot(
            id=f"r{i}", xy=rng.uniform((0, 0), (w, h)), mode=mode, remaining=int(rng.integers(0, 4)),
            hungry=bool(rng.random() < 0.3), speeds={Mode.EXPLORER: 0.5, Mode.RECONSTRUCTOR: 0.25},
        ))
    n_rec = int(round(rec_fraction * n_tasks))
    n_obj = max(1, n_rec // 8)
    centres = rng.uniform((2, 2), (w - 2, h - 2), size=(n_obj, 2))
    rec_xy = centres[rng.integers(n_obj, size=n_rec)] + rng.normal(0.0, 0.8, size=(n_rec, 2))
    exp_xy = rng.uniform((0, 0), (w, h), size=(n_tasks - n_rec, 2))
    tasks = [TaskSlot(TaskKind.RECONSTRUCTION, xy) for xy in rec_xy] + [
        TaskSlot(TaskKind.EXPLORATION, xy) for xy in exp_xy
    ]
    order = rng.permutation(len(tasks))
    tasks = [tasks[i] for i in order]
    pts = np.array([r.xy for r in robots] + [t.xy for t in tasks]).reshape(-1, 2)
    cost = np.sqrt(((pts[:, None, :] - pts[None, :, :]) ** 2).sum(-1))
    if unreachable:
        bad = n_robots + rng.choice(len(tasks), size=min(unreachable, len(tasks)), replace=False)
        cost[bad, :] = np.inf
        cost[:, bad] = np.inf
        cost[bad, bad] = 0.0
    return AssignmentProblem(robots=robots, tasks=tasks, cost=cost)
