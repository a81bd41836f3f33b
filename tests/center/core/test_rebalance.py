"""The end-game re-assignment solver: never worse than what the robots hold, and it finds the obvious splits."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from center.core.rebalance import Legs, TailProblem, evaluate, leg_matrix, solve_tail

LEGS = Legs(explorer_speed=0.6, reconstructor_speed=0.2, switch_s=5.0, approach_m=1.5)


def _problem(robots: np.ndarray, tasks: np.ndarray, current: list[list[int]], start_s=None, recon=None,
             start_recon=None, work=None) -> TailProblem:
    nodes = np.vstack([robots, tasks])
    cost = np.linalg.norm(nodes[:, None, :] - nodes[None, :, :], axis=2)
    t = len(tasks)
    return TailProblem(cost, np.zeros(len(robots)) if start_s is None else np.asarray(start_s, dtype=float),
                       np.zeros(len(robots), bool) if start_recon is None else np.asarray(start_recon, bool),
                       np.zeros(t, bool) if recon is None else np.asarray(recon, bool),
                       np.full(t, 5.0) if work is None else np.asarray(work, dtype=float), current)


def _assert_partition(tours: list[list[int]], n: int) -> None:
    flat = sorted(j for tour in tours for j in tour)
    assert flat == list(range(n))


def test_legs_count_switches_and_take_the_transit_on_long_reconstruction_drives() -> None:
    # an explorer driving 1 m to an exploration task: no switch
    assert LEGS.seconds(np.array(1.0), np.array(False), np.array(False)) == pytest.approx(1 / 0.6)
    # 1 m to a reconstruction view as an explorer: crawl it (5 s) plus one switch, shorter than the transit
    assert LEGS.seconds(np.array(1.0), np.array(False), np.array(True)) == pytest.approx(1 / 0.2 + 5.0)
    # 20 m as a reconstructor: tuck, drive fast, untuck for the last 1.5 m
    fast = (20 - 1.5) / 0.6 + 1.5 / 0.2 + 2 * 5.0
    assert LEGS.seconds(np.array(20.0), np.array(True), np.array(True)) == pytest.approx(fast)
    assert fast < 20 / 0.2
    # no transit configured: the crawl
    assert Legs(0.6, 0.2, 5.0).seconds(np.array(20.0), np.array(True), np.array(True)) == pytest.approx(100.0)


def test_one_robot_holding_every_task_shares_them() -> None:
    robots = np.array([[0.0, 0.0], [20.0, 0.0], [0.0, 20.0], [20.0, 20.0]])
    # three tasks near each corner, all queued on robot 0
    tasks = np.vstack([c + np.array([[0.5, 0.0], [0.0, 0.5], [0.5, 0.5]]) for c in robots])
    problem = _problem(robots, tasks, [list(range(12)), [], [], []])
    before, after = solve_tail(problem, LEGS)
    _assert_partition(after.tours, 12)
    assert after.makespan < 0.3 * before.makespan
    for i in range(4):  # each corner's tasks go to the robot standing there
        assert sorted(after.tours[i]) == [3 * i, 3 * i + 1, 3 * i + 2]


def test_a_good_assignment_is_kept() -> None:
    robots = np.array([[0.0, 0.0], [10.0, 0.0]])
    tasks = np.array([[0.0, 1.0], [0.0, 2.0], [10.0, 1.0], [10.0, 2.0]])
    problem = _problem(robots, tasks, [[0, 1], [2, 3]])
    before, after = solve_tail(problem, LEGS)
    assert after.tours == [[0, 1], [2, 3]]
    assert after.makespan == pytest.approx(before.makespan)


def test_a_busy_robot_is_free_only_after_its_task_in_progress() -> None:
    # robot 1 stands next to the tasks but is busy for 100 s: robot 0 (10 m away) should keep them
    robots = np.array([[0.0, 0.0], [10.0, 0.0]])
    tasks = np.array([[10.0, 1.0], [10.0, 2.0]])
    problem = _problem(robots, tasks, [[0, 1], []], start_s=[0.0, 100.0])
    _, after = solve_tail(problem, LEGS)
    assert after.tours[0] == [0, 1] and after.tours[1] == []


def test_unreachable_tasks_stay_with_the_robot_that_reaches_them() -> None:
    robots = np.array([[0.0, 0.0], [1.0, 0.0]])
    tasks = np.array([[0.0, 3.0], [0.0, 4.0], [0.0, 5.0]])
    problem = _problem(robots, tasks, [[0, 1, 2], []])
    cost = problem.cost.copy()
    cost[1, 2:] = np.inf  # robot 1 reaches no task
    cost[2:, 1] = np.inf
    problem = TailProblem(cost, problem.start_s, problem.start_recon, problem.task_recon, problem.work_s,
                          problem.current)
    _, after = solve_tail(problem, LEGS)
    assert after.tours == [[0, 1, 2], []]
    assert np.isfinite(after.makespan)


def test_a_current_plan_with_an_unroutable_leg_is_left_as_it_is() -> None:
    # robot 0 holds a task it cannot reach: no finite makespan to improve on, and no search (inf - inf
    # warnings in the local search before)
    robots = np.array([[0.0, 0.0], [1.0, 0.0]])
    tasks = np.array([[0.0, 3.0], [0.0, 4.0]])
    problem = _problem(robots, tasks, [[0, 1], []])
    cost = problem.cost.copy()
    cost[0, 2] = cost[2, 0] = np.inf
    problem = TailProblem(cost, problem.start_s, problem.start_recon, problem.task_recon, problem.work_s,
                          problem.current)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        before, after = solve_tail(problem, LEGS)
    assert not np.isfinite(before.makespan)
    assert after.tours == [[0, 1], []]


def test_mode_switches_weigh_in() -> None:
    # two reconstruction views next to robot 1 (a reconstructor) and two exploration views next to robot 0
    # (an explorer), queued the wrong way round: swapping them saves the drives and the switches
    robots = np.array([[0.0, 0.0], [6.0, 0.0]])
    tasks = np.array([[0.0, 1.0], [0.0, 2.0], [6.0, 1.0], [6.0, 2.0]])
    recon = [False, False, True, True]
    problem = _problem(robots, tasks, [[2, 3], [0, 1]], recon=recon, start_recon=[False, True],
                       work=[5.0, 5.0, 10.0, 10.0])
    before, after = solve_tail(problem, LEGS)
    assert sorted(after.tours[0]) == [0, 1] and sorted(after.tours[1]) == [2, 3]
    assert after.makespan < before.makespan - 10.0


@pytest.mark.parametrize("seed", range(12))
def test_never_worse_than_the_current_assignment(seed: int) -> None:
    rng = np.random.default_rng(seed)
    r, t = int(rng.integers(2, 6)), int(rng.integers(1, 33))
    robots = rng.uniform(0, 20, (r, 2))
    tasks = rng.uniform(0, 20, (t, 2))
    owners = rng.integers(0, r, t)
    current = [[int(j) for j in np.flatnonzero(owners == i)] for i in range(r)]
    problem = _problem(robots, tasks, current, start_s=rng.uniform(0, 30, r), recon=rng.random(t) < 0.5,
                       start_recon=rng.random(r) < 0.5, work=rng.uniform(3, 12, t))
    before, after = solve_tail(problem, LEGS)
    _assert_partition(after.tours, t)
    assert after.makespan <= before.makespan + 1e-9
    # the plan's finishing times are what its tours cost
    again = evaluate(problem, leg_matrix(problem, LEGS), after.tours)
    np.testing.assert_allclose(again.finish_s, after.finish_s)


def test_the_local_search_uncrosses_two_queues_a_single_move_cannot() -> None:
    """Each robot holds the other's work: robot 0 one view next to robot 1, robot 1 two views next to robot 0.
    Moving any one task alone makes the makespan longer, so a search of single moves stops there; exchanging
    the one view for the run of two gives each robot the work next to it."""
    from center.core.rebalance import improve

    robots = np.array([[0.0, 0.0], [10.0, 0.0]])
    tasks = np.array([[10.0, 0.5], [0.0, 1.0], [0.0, 1.5]])
    problem = _problem(robots, tasks, [[0], [1, 2]])
    leg = leg_matrix(problem, LEGS)
    tours = improve(problem, leg, [[0], [1, 2]])
    assert sorted(tours[0]) == [1, 2] and tours[1] == [0]
    assert evaluate(problem, leg, tours).makespan < 0.5 * evaluate(problem, leg, [[0], [1, 2]]).makespan
