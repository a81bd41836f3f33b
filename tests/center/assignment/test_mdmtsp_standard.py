from __future__ import annotations

import numpy as np
import pytest

from center.assignment.instances import read_barreto_dat
from center.assignment.mdmtsp_standard import StandardMDMTSPParams, routes_cost, solve_standard_mdmtsp

from .conftest import best_known


@pytest.mark.parametrize("name", ["Gaspelle21-5-f", "Min27-5-f", "Christ50-5-f"])
def test_barreto_within_loose_gap(benchdata, name: str) -> None:
    inst = read_barreto_dat(benchdata / "mdmtsp/DAT/Barreto" / f"{name}.dat")
    # an iteration cap, not a clock: the result must not depend on how loaded the machine is (the 1 s
    # budget figures are in benchmarks/assignment)
    sol = solve_standard_mdmtsp(inst.cost, inst.n_depots, StandardMDMTSPParams(time_limit_s=None, max_iterations=300),
                                np.random.default_rng(0))
    assert len(sol.routes) == inst.n_depots
    served = sorted(c for rt in sol.routes for c in rt)
    assert served == list(range(inst.n_depots, inst.n_depots + len(inst.customers)))
    assert sol.cost == routes_cost(inst.cost, sol.routes)
    assert sol.cost <= 1.05 * best_known(benchdata, name)


def test_deterministic_with_iteration_cap() -> None:
    rng = np.random.default_rng(2)
    xy = rng.uniform(0, 100, size=(33, 2))
    c = np.round(100 * np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)))
    params = StandardMDMTSPParams(time_limit_s=None, max_iterations=30)
    a = solve_standard_mdmtsp(c, 3, params, np.random.default_rng(1))
    b = solve_standard_mdmtsp(c, 3, params, np.random.default_rng(1))
    assert a.routes == b.routes and a.cost == b.cost


def test_rejects_inf_and_bad_params() -> None:
    c = np.zeros((4, 4))
    c[0, 3] = np.inf
    with pytest.raises(ValueError):
        solve_standard_mdmtsp(c, 1)
    with pytest.raises(ValueError):
        StandardMDMTSPParams(time_limit_s=None, max_iterations=None)
