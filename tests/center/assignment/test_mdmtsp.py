from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from center.assignment import ASSIGNERS, GreedyModeAssigner, MDMTSPAssigner, MDMTSPParams, make_assigner
from center.assignment.base import AssignmentProblem, RobotSlot, TaskSlot
from center.assignment.mdmtsp import capacity_energy, cut_long_legs, initial_modes
from center.assignment.random_problems import random_problem
from protocol import Mode, TaskKind

FAST = MDMTSPParams(sa_iterations=15, gmm_iterations=3, tsp_kicks_per_node=2.0, max_leg_m=np.inf)


def _check_valid(problem: AssignmentProblem, tours: dict[str, list[int]]) -> None:
    seen: list[int] = [t for tour in tours.values() for t in tour]
    assert len(seen) == len(set(seen)), "a task assigned twice"
    assert set(tours) == {r.id for r in problem.robots}
    for tour in tours.values():
        kinds = {problem.tasks[t].kind for t in tour}
        assert len(kinds) <= 1, "a robot got two task types"


@settings(max_examples=20, deadline=None)
@given(st.integers(1, 6), st.integers(0, 40), st.integers(0, 1000), st.floats(0.0, 1.0))
def test_assignment_properties(n_robots: int, n_tasks: int, seed: int, rec: float) -> None:
    problem = random_problem(np.random.default_rng(seed), n_robots, n_tasks, rec_fraction=rec)
    out = MDMTSPAssigner(FAST).assign(problem)
    _check_valid(problem, out.tours)
    # no cutoff (max_leg inf), all reachable: every task is assigned exactly once -- unless one robot
    # faces both kinds, where the other kind waits for the next round
    kinds = {t.kind for t in problem.tasks}
    if n_robots >= 2 or len(kinds) <= 1:
        assert out.assigned() == set(range(n_tasks))


def test_cutoff_drops_tail_only() -> None:
    problem = random_problem(np.random.default_rng(4), 3, 50)
    params = MDMTSPParams(sa_iterations=10, max_leg_m=3.0, cutoff_from_index=1)
    a = MDMTSPAssigner(params)
    out = a.assign(problem)
    _check_valid(problem, out.tours)
    r = len(problem.robots)
    for i, rb in enumerate(problem.robots):
        nodes = [i] + [r + t for t in out.tours[rb.id]]
        legs = problem.cost[nodes[:-1], nodes[1:]]
        assert np.all(legs[1:] <= 3.0)
    uncut = MDMTSPAssigner(MDMTSPParams(sa_iterations=10, max_leg_m=np.inf)).assign(problem)
    assert len(out.assigned()) + a.last_stats["cut"] == len(uncut.assigned())


def test_cut_long_legs_rule() -> None:
    c = np.array([[0, 9, 10, 20], [9, 0, 1, 11], [10, 1, 0, 10], [20, 11, 10, 0]], dtype=float)
    assert cut_long_legs(c, [0, 1, 2, 3], max_leg=5.0, from_index=0) == 0
    assert cut_long_legs(c, [0, 1, 2, 3], max_leg=5.0, from_index=1) == 2
    assert cut_long_legs(c, [0, 1, 2, 3], max_leg=50.0, from_index=0) == 3


def test_capacity_energy_is_equation_3() -> None:
    new = np.array([3, 0, 5, 2])
    rest = np.array([1, 2, 0, 0])
    loads = [n + r for n, r in zip(new, rest, strict=True)]
    c_r = sum(loads) / len(loads)
    expected = sum((x - c_r) ** 2 for x in loads)
    assert np.isclose(capacity_energy(new, rest), expected)


def test_same_seed_same_result_and_registered() -> None:
    problem = random_problem(np.random.default_rng(7), 5, 60)
    a = MDMTSPAssigner(MDMTSPParams(sa_iterations=20), seed=3).assign(problem)
    b = MDMTSPAssigner(MDMTSPParams(sa_iterations=20), seed=3).assign(problem)
    assert a.tours == b.tours
    assert ASSIGNERS["mdmtsp"] is MDMTSPAssigner
    assert make_assigner("mdmtsp").name == "mdmtsp"
    assert make_assigner("greedy").name == "greedy"


def test_time_budget_respected() -> None:
    problem = random_problem(np.random.default_rng(1), 12, 300)
    params = MDMTSPParams(time_budget_s=0.3, sa_iterations=10_000)
    t = time.perf_counter()
    out = MDMTSPAssigner(params).assign(problem)
    assert time.perf_counter() - t < 0.3 * 3 + 0.5  # generous: the machine may be loaded
    _check_valid(problem, out.tours)


def test_unreachable_tasks_dropped() -> None:
    problem = random_problem(np.random.default_rng(2), 4, 30, unreachable=5)
    bad = {t for t in range(30) if not np.isfinite(problem.cost[:4, 4 + t]).any()}
    assert len(bad) == 5
    for assigner in (MDMTSPAssigner(FAST), GreedyModeAssigner()):
        out = assigner.assign(problem)
        _check_valid(problem, out.tours)
        assert not out.assigned() & bad


def test_task_unreachable_by_its_mode_is_dropped() -> None:
    speeds = {Mode.EXPLORER: 0.5, Mode.RECONSTRUCTOR: 0.25}
    robots = [RobotSlot("a", np.zeros(2), Mode.EXPLORER, 0, True, speeds),
              RobotSlot("b", np.ones(2), Mode.RECONSTRUCTOR, 0, True, speeds)]
    tasks = [TaskSlot(TaskKind.EXPLORATION, np.array([1.0, 0.0])),
             TaskSlot(TaskKind.RECONSTRUCTION, np.array([0.0, 1.0]))]
    cost = np.array([[0, 1, 1, 1], [1, 0, 1, np.inf], [1, 1, 0, 1], [1, np.inf, 1, 0]], dtype=float)
    # only explorer a reaches the reconstruction task; without SA the split keeps a explorer, b
    # reconstructor, so the reconstruction task has no robot of its mode and is dropped
    params = MDMTSPParams(sa_iterations=0, max_leg_m=np.inf)
    out = MDMTSPAssigner(params).assign(AssignmentProblem(robots, tasks, cost))
    _check_valid(AssignmentProblem(robots, tasks, cost), out.tours)
    assert out.tours["a"] == [0] and out.tours["b"] == []


def test_split_that_reaches_every_task_beats_one_that_drops_them() -> None:
    """Found in a large-scene run: the planning map had two parts; the busy explorer's queue ended in the
    part with the reconstruction tasks, the three hungry robots stood in the part with the frontiers. The
    split with one explorer (the busy one) and three reconstructors reached no task and scored best (no
    drive, even loads): a round generated 11 tasks and gave none. With every robot an explorer save the
    busy one, every task has an owner."""
    speeds = {Mode.EXPLORER: 0.5, Mode.RECONSTRUCTOR: 0.25}
    robots = [RobotSlot("busy", np.array([0.0, 0.0]), Mode.EXPLORER, 8, False, speeds),
              RobotSlot("r1", np.array([10.0, 0.0]), Mode.RECONSTRUCTOR, 0, True, speeds),
              RobotSlot("r2", np.array([10.0, 1.0]), Mode.EXPLORER, 1, True, speeds),
              RobotSlot("r3", np.array([10.0, 2.0]), Mode.EXPLORER, 0, True, speeds)]
    exp_xy = [np.array([11.0, float(i)]) for i in range(4)]
    rec_xy = [np.array([0.0, 1.0 + i]) for i in range(3)]
    tasks = ([TaskSlot(TaskKind.EXPLORATION, xy) for xy in exp_xy]
             + [TaskSlot(TaskKind.RECONSTRUCTION, xy) for xy in rec_xy])
    xy = np.array([r.xy for r in robots] + exp_xy + rec_xy)
    part = np.array([0, 1, 1, 1] + [1] * 4 + [0] * 3)  # which part of the map each node lies in
    cost = np.linalg.norm(xy[:, None] - xy[None, :], axis=2)
    cost[part[:, None] != part[None, :]] = np.inf
    problem = AssignmentProblem(robots, tasks, cost)
    for seed in range(5):
        assigner = MDMTSPAssigner(MDMTSPParams(max_leg_m=np.inf), seed=seed)
        out = assigner.assign(problem)
        _check_valid(problem, out.tours)
        assert out.assigned() == set(range(7)), (seed, out.tours)
        assert set(out.tours["busy"]) == {4, 5, 6}  # the reconstruction tasks, in its part
        assert assigner.last_stats["dropped_unreachable"] == 0


def test_initial_modes_proportion_and_preference() -> None:
    rng = np.random.default_rng(0)
    modes = [Mode.EXPLORER, Mode.RECONSTRUCTOR, Mode.RECONSTRUCTOR, Mode.EXPLORER]
    flags = initial_modes(modes, n_exp=30, n_rec=10, rng=rng)
    assert flags.sum() == 3 and flags[0] and flags[3]
    assert initial_modes(modes, 1, 100, rng).sum() == 1  # at least one per mode
    assert initial_modes(modes, 0, 5, rng).sum() == 0
    assert initial_modes(modes, 5, 0, rng).all()


def test_params_validate_and_from_dict() -> None:
    assert MDMTSPParams.from_dict({"w_capacity": 2.0}).w_capacity == 2.0
    with pytest.raises(ValueError):
        MDMTSPParams.from_dict({"nope": 1})
    with pytest.raises(ValueError):
        MDMTSPParams(time_budget_s=0)
    with pytest.raises(ValueError):
        MDMTSPParams(sa_cooling=1.5)


def test_travel_seconds_with_transit() -> None:
    speeds = {Mode.EXPLORER: 0.5, Mode.RECONSTRUCTOR: 0.1}
    plain = RobotSlot("a", np.zeros(2), Mode.EXPLORER, 0, True, speeds)
    tucked = RobotSlot("b", np.zeros(2), Mode.EXPLORER, 0, True, speeds, transit=(1.5, 5.0))
    d = np.array([0.0, 1.0, 3.0, 10.0])
    np.testing.assert_allclose(plain.travel_seconds(d, Mode.RECONSTRUCTOR), d / 0.1)
    # 1 m crawls (10 s); 10 m runs: 8.5 m at 0.5 + 1.5 m at 0.1 + two 5 s switches
    np.testing.assert_allclose(tucked.travel_seconds(d, Mode.RECONSTRUCTOR), [0.0, 10.0, 3 + 15 + 10, 17 + 15 + 10])
    np.testing.assert_allclose(tucked.travel_seconds(d, Mode.EXPLORER), d / 0.5)


_FAR_SPEEDS = {Mode.EXPLORER: 0.5, Mode.RECONSTRUCTOR: 0.1}


def _far_views_energy(mode: Mode, transit: tuple[float, float] | None = None, switch_s: float = 0.0) -> float:
    """E'_d of sending one robot at the origin, its path ending in ``mode``, as the reconstructor of two views
    1 m apart 10 m away."""
    from center.assignment.mdmtsp import _Evaluator

    tasks = [TaskSlot(TaskKind.RECONSTRUCTION, np.array([10.0, 0.0])),
             TaskSlot(TaskKind.RECONSTRUCTION, np.array([10.0, 1.0]))]
    pts = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 1.0]])
    cost = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    robots = [RobotSlot("a", pts[0], mode, 0, True, _FAR_SPEEDS, transit, None, switch_s)]
    ev = _Evaluator(AssignmentProblem(robots, tasks, cost), np.array([True, True]), MDMTSPParams(w_capacity=0.0))
    return ev.energy(np.array([False]))[0]


def test_mode_split_weighs_a_transiting_reconstructor_by_its_travel_time() -> None:
    """E'_d of the simulated annealing over modes: a robot 10 m from two reconstruction tasks 1 m apart costs
    10 + 100 s crawling but 10 + 37 s with the 10 m driven arm tucked (8.5 m at 0.5 m/s, 1.5 m at 0.1 m/s, one
    5 s switch for a robot that arrives an explorer, two for one that arrives a reconstructor: 10 + 42 s), so
    with transit a split sending a far robot as reconstructor is cheaper."""
    assert _far_views_energy(Mode.EXPLORER) == pytest.approx(110.0)  # switch_s left at 0: no switch priced
    assert _far_views_energy(Mode.RECONSTRUCTOR) == pytest.approx(110.0)
    assert _far_views_energy(Mode.EXPLORER, (1.5, 5.0)) == pytest.approx(47.0)
    assert _far_views_energy(Mode.RECONSTRUCTOR, (1.5, 5.0)) == pytest.approx(52.0)


def test_mode_split_prices_the_switch_of_a_robot_given_the_other_modes_tasks() -> None:
    """The robot's own leg starts in the mode its path ends in: with a 5 s switch, an explorer sent as a
    reconstructor pays it once (10 + 100 + 5 s), a robot already a reconstructor does not, and the legs
    between its tasks never do."""
    assert _far_views_energy(Mode.EXPLORER, switch_s=5.0) == pytest.approx(115.0)
    assert _far_views_energy(Mode.RECONSTRUCTOR, switch_s=5.0) == pytest.approx(110.0)


def _far_idle_robots_problem() -> AssignmentProblem:
    """Four idle explorers, eight views within 1-5 m of the first and 7-30 m from the others (NoFlow, medium
    seed 0: the GMM gave all eight to r0 while r1-r3 waited)."""
    robots_xy = np.array([(8.05, 7.39), (2.05, 3.35), (1.75, 17.35), (9.25, 14.15)])
    tasks_xy = np.array([(12.2, 7.3), (11.4, 7.2), (11.1, 7.4), (12.3, 7.4), (12.8, 8.0), (12.7, 9.0),
                         (12.9, 8.3), (13.3, 8.0)])
    pts = np.vstack([robots_xy, tasks_xy])
    cost = 1.3 * np.linalg.norm(pts[:, None] - pts[None], axis=2)
    speeds = {Mode.EXPLORER: 0.6, Mode.RECONSTRUCTOR: 0.2}
    robots = [RobotSlot(f"r{i}", xy, Mode.EXPLORER, 0, True, speeds) for i, xy in enumerate(robots_xy)]
    return AssignmentProblem(robots, [TaskSlot(TaskKind.EXPLORATION, xy) for xy in tasks_xy], cost, synchronous=True)


def test_refinement_gives_far_idle_robots_a_share() -> None:
    problem = _far_idle_robots_problem()
    without = MDMTSPAssigner(MDMTSPParams(refine_batch=0))
    lengths = sorted(len(t) for t in without.assign(problem).tours.values())
    assert lengths == [0, 0, 0, 8]  # the GMM alone: the failure the move search exists for
    with_refine = MDMTSPAssigner()
    tours = with_refine.assign(problem).tours
    _check_valid(problem, tours)
    assert max(len(t) for t in tours.values()) <= 5
    assert sum(len(t) for t in tours.values()) == 8
    assert with_refine.last_stats["energy"] < without.last_stats["energy"]


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 8), st.integers(1, 50), st.integers(0, 1000), st.floats(0.0, 1.0))
def test_refinement_never_raises_the_energy(n_robots: int, n_tasks: int, seed: int, rec: float) -> None:
    """The move search descends on the SA's energy: the round it returns scores no worse than the GMM's."""
    problem = dataclasses.replace(random_problem(np.random.default_rng(seed), n_robots, n_tasks, rec_fraction=rec),
                                  synchronous=True)
    plain = MDMTSPAssigner(dataclasses.replace(FAST, refine_batch=0), seed=seed)
    refined = MDMTSPAssigner(FAST, seed=seed)
    out = refined.assign(problem)
    plain.assign(problem)
    _check_valid(problem, out.tours)
    assert refined.last_stats["energy"] <= plain.last_stats["energy"] + 1e-9


def test_the_move_search_runs_on_synchronous_rounds_only_unless_asked_for_the_task_flow() -> None:
    """A task-flow round (robots ask again when they run low) keeps the GMM's clusters; a synchronous one,
    which the whole fleet waits for, gets the move search, and ``refine_task_flow`` gives it to both."""
    flow = dataclasses.replace(_far_idle_robots_problem(), synchronous=False)
    assert sorted(len(t) for t in MDMTSPAssigner().assign(flow).tours.values()) == [0, 0, 0, 8]
    both = MDMTSPAssigner(MDMTSPParams(refine_task_flow=True))
    assert max(len(t) for t in both.assign(flow).tours.values()) <= 5
    assert max(len(t) for t in MDMTSPAssigner().assign(_far_idle_robots_problem()).tours.values()) <= 5


def test_refine_batch_validated() -> None:
    with pytest.raises(ValueError, match="refine_batch"):
        MDMTSPParams(refine_batch=-1)
