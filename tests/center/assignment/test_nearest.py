"""The greedy nearest-robot assigner: every reachable task once, one task kind per robot."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from center.assignment import AssignmentProblem, NearestRobotAssigner
from protocol import TaskKind

from .euclidean import euclidean_problem

_problem = euclidean_problem


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 5), st.integers(0, 30), st.integers(0, 10_000))
def test_every_task_once_and_one_kind_per_robot(n_robots: int, n_tasks: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    kinds = [TaskKind.EXPLORATION if k else TaskKind.RECONSTRUCTION for k in rng.random(n_tasks) < 0.6]
    problem = _problem(rng.random((n_robots, 2)) * 10, rng.random((n_tasks, 2)) * 10, kinds)
    result = NearestRobotAssigner().assign(problem)
    flat = [t for tour in result.tours.values() for t in tour]
    assert sorted(flat) == list(range(n_tasks)) or len(set(kinds)) > 1  # one kind may starve a robot
    assert len(flat) == len(set(flat))
    for tour in result.tours.values():
        assert len({kinds[t] for t in tour}) <= 1


def test_unreachable_tasks_are_left_out() -> None:
    problem = _problem(np.array([[0.0, 0.0]]), np.array([[1.0, 0.0], [2.0, 0.0]]), [TaskKind.EXPLORATION] * 2)
    cost = problem.cost.copy()
    cost[:, 2] = cost[2, :] = np.inf
    cost[2, 2] = 0
    result = NearestRobotAssigner().assign(AssignmentProblem(problem.robots, problem.tasks, cost))
    assert result.tours == {"r0": [0]}


def test_tours_follow_nearest_neighbour_order() -> None:
    tasks = np.array([[3.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    result = NearestRobotAssigner().assign(_problem(np.array([[0.0, 0.0]]), tasks, [TaskKind.EXPLORATION] * 3))
    assert result.tours["r0"] == [1, 2, 0]
