from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from center.assignment.instances import read_tsplib
from center.assignment.tsp import TSPParams, path_length, solve_tsp, tour_length

OPT = {"eil51": 426, "berlin52": 7542, "st70": 675}


@pytest.mark.parametrize("name", sorted(OPT))
def test_tsplib_gap_within_two_percent(benchdata, name: str) -> None:
    inst = read_tsplib(benchdata / "tsplib" / f"{name}.tsp")
    # a kick budget, not a clock, so the result does not depend on machine load (timings: benchmarks/)
    params = TSPParams(time_limit_s=None, max_kicks=500, stall_kicks_per_node=1e9)
    res = solve_tsp(inst.cost, params=params, rng=np.random.default_rng(1))
    assert sorted(res.order) == list(range(inst.cost.shape[0]))
    assert res.length == tour_length(inst.cost, res.order)
    assert res.length <= OPT[name] * 1.02


def _brute_open(c: np.ndarray) -> float:
    n = c.shape[0]
    return min(path_length(c, [0, *p]) for p in itertools.permutations(range(1, n)))


def _brute_closed(c: np.ndarray) -> float:
    n = c.shape[0]
    return min(tour_length(c, [0, *p]) for p in itertools.permutations(range(1, n)))


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 8), st.integers(0, 10_000))
def test_small_instances_optimal(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 10, size=(n, 2))
    c = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1))
    params = TSPParams(time_limit_s=None, kicks_per_node=20)
    op = solve_tsp(c, start=0, closed=False, params=params, rng=np.random.default_rng(0))
    assert op.order[0] == 0 and sorted(op.order) == list(range(n))
    assert op.length <= _brute_open(c) + 1e-9 * 1.0001 or np.isclose(op.length, _brute_open(c))
    cl = solve_tsp(c, params=params, rng=np.random.default_rng(0))
    assert sorted(cl.order) == list(range(n))
    assert np.isclose(cl.length, _brute_closed(c)) or cl.length < _brute_closed(c)


def test_open_path_start_and_determinism() -> None:
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, 20, size=(60, 2))
    c = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1))
    params = TSPParams(time_limit_s=None, kicks_per_node=4)
    a = solve_tsp(c, start=7, closed=False, params=params, rng=np.random.default_rng(5))
    b = solve_tsp(c, start=7, closed=False, params=params, rng=np.random.default_rng(5))
    assert a.order == b.order and a.order[0] == 7
    assert np.isclose(a.length, path_length(c, a.order))
    closed = solve_tsp(c, params=params, rng=np.random.default_rng(5))
    assert a.length <= closed.length + 1e-9  # an open path is never longer than the best tour


def test_inf_entries_are_tolerated() -> None:
    c = np.array([[0, 1, np.inf, 2], [1, 0, 1, np.inf], [np.inf, 1, 0, 1], [2, np.inf, 1, 0]], dtype=float)
    res = solve_tsp(c, start=0, closed=False, params=TSPParams(time_limit_s=None))
    assert np.isfinite(res.length) and sorted(res.order) == [0, 1, 2, 3]


def test_params_validate() -> None:
    with pytest.raises(ValueError):
        TSPParams(neighbours=1)
    with pytest.raises(ValueError):
        TSPParams(time_limit_s=-1)
