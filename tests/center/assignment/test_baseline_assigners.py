"""The baselines' assigners: Dong's capacity-balanced allocation + TSP, Liu's next-best-object order."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from center.assignment import AssignmentProblem, BalancedAssigner, NextBestObjectAssigner
from center.assignment.tsp import path_length
from protocol import TaskKind

from .euclidean import euclidean_problem

_problem = euclidean_problem


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 5), st.integers(0, 25), st.integers(0, 10_000))
def test_balanced_gives_every_task_once_within_capacity(n_robots: int, n_tasks: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    problem = _problem(rng.random((n_robots, 2)) * 10, rng.random((n_tasks, 2)) * 10)
    tours = BalancedAssigner().assign(problem).tours
    flat = [t for tour in tours.values() for t in tour]
    assert sorted(flat) == list(range(n_tasks))
    cap = math.ceil(n_tasks / n_robots) if n_tasks else 0
    assert all(len(tour) <= cap for tour in tours.values())


def test_balanced_splits_a_cluster_the_nearest_robot_would_take_alone() -> None:
    # eight tasks next to r0, r1 far away: a nearest-robot rule gives r0 all eight; balance gives 4 + 4
    robots = np.array([[0.0, 0.0], [20.0, 0.0]])
    tasks = np.column_stack([np.linspace(1, 3, 8), np.zeros(8)])
    tours = BalancedAssigner().assign(_problem(robots, tasks)).tours
    assert len(tours["r0"]) == len(tours["r1"]) == 4
    assert set(tours["r0"]) == {0, 1, 2, 3}  # the cheaper half goes to the nearer robot


def test_balanced_orders_each_share_as_a_short_open_path() -> None:
    robots = np.array([[0.0, 0.0]])
    tasks = np.array([[3.0, 0.0], [1.0, 0.0], [4.0, 0.0], [2.0, 0.0]])
    problem = _problem(robots, tasks)
    tour = BalancedAssigner().assign(problem).tours["r0"]
    assert tour == [1, 3, 0, 2]
    assert math.isclose(path_length(problem.cost, [0] + [1 + t for t in tour]), 4.0)


def test_balanced_drops_unreachable_tasks() -> None:
    problem = _problem(np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([[1.0, 0.0], [2.0, 0.0]]))
    cost = problem.cost.copy()
    cost[:, 3] = cost[3, :] = np.inf
    cost[3, 3] = 0.0
    tours = BalancedAssigner().assign(AssignmentProblem(problem.robots, problem.tasks, cost)).tours
    assert sorted(t for tour in tours.values() for t in tour) == [0]


def _with_objects(problem: AssignmentProblem, instances: list[int | None], focus: list[int | None]) -> AssignmentProblem:
    tasks = [replace(t, instance=i) for t, i in zip(problem.tasks, instances, strict=True)]
    robots = [replace(r, focus=f) for r, f in zip(problem.robots, focus, strict=True)]
    return AssignmentProblem(robots, tasks, problem.cost)


def test_nbo_gives_one_task_a_round_objects_before_views() -> None:
    robots = np.array([[0.0, 0.0]])
    tasks = np.array([[1.0, 0.0], [5.0, 0.0], [2.0, 0.0], [9.0, 0.0]])
    kinds = [TaskKind.EXPLORATION, TaskKind.RECONSTRUCTION, TaskKind.EXPLORATION, TaskKind.RECONSTRUCTION]
    problem = _with_objects(_problem(robots, tasks, kinds), [None, 7, None, 8], [None])
    assert NextBestObjectAssigner().assign(problem).tours["r0"] == [1]  # the nearest object's view, only it
    views_only = _problem(robots, tasks[[0, 2]])
    assert NextBestObjectAssigner().assign(views_only).tours["r0"] == [0]  # then the nearest view


def test_nbo_stays_with_its_object_of_interest_while_it_has_views() -> None:
    robots = np.array([[0.0, 0.0], [10.0, 0.0]])
    tasks = np.array([[1.0, 0.0], [6.0, 0.0], [8.0, 0.0], [0.5, 0.0]])
    kinds = [TaskKind.RECONSTRUCTION] * 3 + [TaskKind.EXPLORATION]
    problem = _with_objects(_problem(robots, tasks, kinds), [3, 4, 4, None], [4, None])
    tours = NextBestObjectAssigner().assign(problem).tours
    assert tours["r0"] == [1]  # object 4's nearest view, though object 3's is nearer
    assert tours["r1"] == [2]  # the turns do not hand out a task twice
    done = _with_objects(_problem(robots[:1], tasks[[0, 3]], kinds[:1] + kinds[3:]), [3, None], [4])
    assert NextBestObjectAssigner().assign(done).tours["r0"] == [0]  # object 4 has no view left: the next object


def test_nbo_with_no_tasks_or_robots() -> None:
    assert NextBestObjectAssigner().assign(_problem(np.array([[0.0, 0.0]]), np.zeros((0, 2)))).tours == {"r0": []}
