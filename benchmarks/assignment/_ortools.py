"""OR-Tools routing wrappers for the comparisons (benchmark-only dependency: ``pip install ortools``)."""

from __future__ import annotations

import numpy as np


def ortools_routes(cost: np.ndarray, starts: list[int], ends: list[int], time_limit_s: float,
                   allowed: dict[int, list[int]] | None = None) -> list[list[int]] | None:
    """Min-sum vehicle routes over an integer matrix (GLS, time-limited); None if ortools is missing.

    ``allowed`` maps node -> vehicles that may serve it. Returned routes include start and end nodes.
    """
    try:
        from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    except ImportError:
        return None
    c = np.asarray(cost, dtype=np.int64)
    mgr = pywrapcp.RoutingIndexManager(c.shape[0], len(starts), starts, ends)
    routing = pywrapcp.RoutingModel(mgr)
    cl = c.tolist()

    def cb(i: int, j: int) -> int:
        return cl[mgr.IndexToNode(i)][mgr.IndexToNode(j)]

    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitCallback(cb))
    if allowed:
        for node, vehicles in allowed.items():
            routing.VehicleVar(mgr.NodeToIndex(node)).SetValues([int(v) for v in vehicles])
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(max(1, int(time_limit_s * 1000)))
    sol = routing.SolveWithParameters(params)
    if sol is None:
        return None
    routes = []
    for v in range(len(starts)):
        idx = routing.Start(v)
        route = []
        while not routing.IsEnd(idx):
            route.append(mgr.IndexToNode(idx))
            idx = sol.Value(routing.NextVar(idx))
        route.append(mgr.IndexToNode(idx))
        routes.append(route)
    return routes
