"""The standard multi-depot multiple TSP: one closed tour per depot, min-sum, empty tours allowed.

Used to check the routing core against published best-known results (Barreto instances, LKH-3) and
by ``asyncscan solve mdmtsp``. The paper's modified problem (modes, capacity, open paths) lives in
:mod:`center.assignment.mdmtsp`; this one has no mode constraint.

Method: an iterated local search over route lists.

* Start: every customer to its nearest depot, each route ordered by :func:`~.tsp.solve_tsp`.
* Local search, best improvement, every move evaluated at once as a NumPy matrix over the solution's
  edges: segment relocation (1..3 customers, both orientations, within or across routes: covers
  relocate and Or-opt), customer swap between routes, intra-route 2-opt.
* Perturbation: ruin and recreate -- remove a random customer's nearest neighbours and reinsert them
  by cheapest insertion -- accepted by a threshold that falls linearly to zero over the budget; the
  best solution seen is kept.

Costs are assumed symmetric (Euclidean instances, graph distances). Deterministic for a seed when
``time_limit_s`` does not bind (``max_iterations`` does).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .tsp import TSPParams, solve_tsp

__all__ = ["MDMTSPSolution", "StandardMDMTSPParams", "routes_cost", "solve_standard_mdmtsp"]


@dataclass(frozen=True)
class StandardMDMTSPParams:
    time_limit_s: float | None = 1.0
    max_iterations: int | None = None
    ruin_min: int = 3
    ruin_max_fraction: float = 0.12
    threshold_start: float = 0.01  # acceptance slack as a fraction of the current cost, falls to 0
    route_ruin_probability: float = 0.1  # ruin a whole route instead of a neighbourhood

    def __post_init__(self) -> None:
        if self.time_limit_s is None and self.max_iterations is None:
            raise ValueError("set time_limit_s or max_iterations (or both)")
        if self.time_limit_s is not None and self.time_limit_s < 0:
            raise ValueError(f"time_limit_s must be >= 0, got {self.time_limit_s}")
        if self.max_iterations is not None and self.max_iterations < 0:
            raise ValueError(f"max_iterations must be >= 0, got {self.max_iterations}")
        if self.ruin_min < 1:
            raise ValueError(f"ruin_min must be >= 1, got {self.ruin_min}")
        if not 0 < self.ruin_max_fraction <= 1:
            raise ValueError(f"ruin_max_fraction must be in (0, 1], got {self.ruin_max_fraction}")
        if not 0 <= self.route_ruin_probability <= 1:
            raise ValueError(f"route_ruin_probability must be in [0, 1], got {self.route_ruin_probability}")
        if self.threshold_start < 0:
            raise ValueError(f"threshold_start must be >= 0, got {self.threshold_start}")


@dataclass(frozen=True)
class MDMTSPSolution:
    routes: list[list[int]]  # per depot: customer node indices in visiting order (depot excluded)
    cost: float
    iterations: int


def routes_cost(cost: np.ndarray, routes: list[list[int]]) -> float:
    """Sum of closed tours depot -> route -> depot (depot r is node r)."""
    total = 0.0
    for dep, route in enumerate(routes):
        if route:
            seq = np.asarray([dep, *route, dep], dtype=np.int64)
            total += float(cost[seq[:-1], seq[1:]].sum())
    return total


class _Edges:
    """Flat arrays of the solution's edges and customers, rebuilt after each move."""

    def __init__(self, routes: list[list[int]]) -> None:
        ea: list[int] = []
        eb: list[int] = []
        er: list[int] = []
        ek: list[int] = []
        for r, route in enumerate(routes):
            seq = [r, *route, r]
            ea.extend(seq[:-1])
            eb.extend(seq[1:])
            er.extend([r] * (len(seq) - 1))
            ek.extend(range(len(seq) - 1))
        self.ea = np.asarray(ea, dtype=np.int64)
        self.eb = np.asarray(eb, dtype=np.int64)
        self.er = np.asarray(er, dtype=np.int64)
        self.ek = np.asarray(ek, dtype=np.int64)


def _segments(routes: list[list[int]], max_len: int) -> tuple[np.ndarray, ...]:
    """(u, v, p, q, route, k, L) for every run of 1..max_len consecutive customers."""
    cols: list[list[np.ndarray]] = [[] for _ in range(7)]
    for r, route in enumerate(routes):
        m = len(route)
        if m == 0:
            continue
        s = np.asarray([r, *route, r], dtype=np.int64)
        for length in range(1, min(max_len, m) + 1):
            ks = np.arange(1, m - length + 2)
            for col, arr in zip(
                cols,
                (s[ks], s[ks + length - 1], s[ks - 1], s[ks + length], np.full(ks.size, r), ks,
                 np.full(ks.size, length)),
                strict=True,
            ):
                col.append(arr)
    if not cols[0]:
        return tuple(np.zeros(0, dtype=np.int64) for _ in range(7))
    return tuple(np.concatenate(c) for c in cols)


def _customer_arrays(routes: list[list[int]]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(customer, prev, next, route) for every routed customer."""
    cu: list[int] = []
    pv: list[int] = []
    nx: list[int] = []
    rr: list[int] = []
    for r, route in enumerate(routes):
        seq = [r, *route, r]
        cu.extend(seq[1:-1])
        pv.extend(seq[:-2])
        nx.extend(seq[2:])
        rr.extend([r] * len(route))
    return tuple(np.asarray(a, dtype=np.int64) for a in (cu, pv, nx, rr))  # type: ignore[return-value]


def _best_move(d: np.ndarray, routes: list[list[int]], max_seg: int) -> tuple[float, tuple] | None:
    """The single best improving move (relocate segment, swap, 2-opt) or None."""
    e = _Edges(routes)
    dab = d[e.ea, e.eb]
    best: tuple[float, tuple] | None = None
    eps = 1e-9
    # --- segment relocation (relocate / Or-opt), both orientations
    u, v, p, q, sr, sk, sl = _segments(routes, max_seg)
    if u.size:
        gain = d[p, u] + d[v, q] - d[p, q]
        du_a, dv_b = d[np.ix_(u, e.ea)], d[np.ix_(v, e.eb)]
        fwd = du_a + dv_b - dab[None, :]
        rev = d[np.ix_(v, e.ea)] + d[np.ix_(u, e.eb)] - dab[None, :]
        rev[sl == 1] = np.inf
        invalid = (sr[:, None] == e.er[None, :]) & (e.ek[None, :] >= sk[:, None] - 1) & (
            e.ek[None, :] <= (sk + sl - 1)[:, None]
        )
        ins = np.minimum(fwd, rev)
        ins[invalid] = np.inf
        delta = ins - gain[:, None]
        i = int(np.argmin(delta))
        si, ei = divmod(i, delta.shape[1])
        if delta[si, ei] < -eps:
            best = (float(delta[si, ei]), ("relocate", int(sr[si]), int(sk[si]), int(sl[si]), int(e.er[ei]),
                                           int(e.ek[ei]), bool(rev[si, ei] < fwd[si, ei])))
    # --- swap two customers of different routes
    cu, pv, nx, rr = _customer_arrays(routes)
    if cu.size > 1:
        rem = d[pv, cu] + d[cu, nx]
        put = d[np.ix_(pv, cu)] + d[np.ix_(nx, cu)]  # put[i, j]: customer j placed where i was
        delta = put - rem[:, None] + put.T - rem[None, :]
        delta[rr[:, None] == rr[None, :]] = np.inf
        i = int(np.argmin(delta))
        a, b = divmod(i, delta.shape[1])
        if delta[a, b] < -eps and (best is None or delta[a, b] < best[0]):
            best = (float(delta[a, b]), ("swap", int(cu[a]), int(cu[b])))
    # --- intra-route 2-opt
    if e.ea.size > 2:
        delta = d[np.ix_(e.ea, e.ea)] + d[np.ix_(e.eb, e.eb)] - dab[:, None] - dab[None, :]
        ok = (e.er[:, None] == e.er[None, :]) & (e.ek[None, :] >= e.ek[:, None] + 2)
        delta[~ok] = np.inf
        i = int(np.argmin(delta))
        a, b = divmod(i, delta.shape[1])
        if delta[a, b] < -eps and (best is None or delta[a, b] < best[0]):
            best = (float(delta[a, b]), ("2opt", int(e.er[a]), int(e.ek[a]), int(e.ek[b])))
    # --- move a whole route to another depot (swap with that depot's route)
    mv = _best_depot_move(d, routes)
    if mv is not None and mv[0] < -eps and (best is None or mv[0] < best[0]):
        best = mv
    return best


def _depot_insertions(d: np.ndarray, routes: list[list[int]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per route r and depot s: cost of r's customer cycle closed through s, the best cut, r's cost."""
    n_dep = len(routes)
    ins = np.zeros((n_dep, n_dep))
    cut = np.zeros((n_dep, n_dep), dtype=np.int64)
    old = np.zeros(n_dep)
    deps = np.arange(n_dep)
    for r, route in enumerate(routes):
        if not route:
            continue
        c = np.asarray(route, dtype=np.int64)
        nxt = np.roll(c, -1)
        cyc = float(d[c, nxt].sum()) if c.size > 1 else 0.0
        add = d[np.ix_(c, deps)] + d[np.ix_(nxt, deps)] - d[c, nxt][:, None]  # (m, D)
        cut[r] = np.argmin(add, axis=0)
        ins[r] = cyc + add[cut[r], deps]
        old[r] = ins[r, r]
    return ins, cut, old


def _best_depot_move(d: np.ndarray, routes: list[list[int]]) -> tuple[float, tuple] | None:
    ins, cut, old = _depot_insertions(d, routes)
    nonempty = np.asarray([bool(rt) for rt in routes])
    delta = ins + ins.T - old[:, None] - old[None, :]
    delta[~nonempty[:, None] & ~nonempty[None, :]] = np.inf
    # an empty route contributes nothing: ins[r, s] is 0 for empty r already
    np.fill_diagonal(delta, np.inf)
    i = int(np.argmin(delta))
    r, s_ = divmod(i, delta.shape[1])
    if not np.isfinite(delta[r, s_]):
        return None
    return float(delta[r, s_]), ("depot", int(r), int(s_), int(cut[r, s_]), int(cut[s_, r]))


def _apply(routes: list[list[int]], move: tuple) -> None:
    kind = move[0]
    if kind == "relocate":
        _, r, k, length, r2, ek2, reverse = move
        seg = routes[r][k - 1 : k - 1 + length]
        del routes[r][k - 1 : k - 1 + length]
        if reverse:
            seg = seg[::-1]
        at = ek2
        if r2 == r and ek2 > k + length - 1:
            at -= length
        routes[r2][at:at] = seg
    elif kind == "swap":
        _, a, b = move
        ra = next(i for i, rt in enumerate(routes) if a in rt)
        rb = next(i for i, rt in enumerate(routes) if b in rt)
        ia, ib = routes[ra].index(a), routes[rb].index(b)
        routes[ra][ia], routes[rb][ib] = b, a
    elif kind == "depot":
        _, r, s_, cut_r, cut_s = move
        new_s = routes[r][cut_r + 1 :] + routes[r][: cut_r + 1]
        new_r = routes[s_][cut_s + 1 :] + routes[s_][: cut_s + 1]
        routes[r], routes[s_] = new_r, new_s
    else:  # 2opt: reverse seq positions i+1..j == route indices i..j-1
        _, r, i, j = move
        routes[r][i:j] = routes[r][i:j][::-1]


def _local_search(d: np.ndarray, routes: list[list[int]], deadline: float | None, max_seg: int = 3) -> None:
    while deadline is None or time.perf_counter() < deadline:
        mv = _best_move(d, routes, max_seg)
        if mv is None:
            return
        _apply(routes, mv[1])


def _cheapest_insert(d: np.ndarray, routes: list[list[int]], cust: int) -> None:
    e = _Edges(routes)
    ins = d[e.ea, cust] + d[cust, e.eb] - d[e.ea, e.eb]
    i = int(np.argmin(ins))
    routes[int(e.er[i])].insert(int(e.ek[i]), cust)


def solve_standard_mdmtsp(
    cost: np.ndarray,
    n_depots: int,
    params: StandardMDMTSPParams | None = None,
    rng: np.random.Generator | None = None,
) -> MDMTSPSolution:
    """Min-sum closed tours, one per depot; depots are nodes ``0..n_depots-1``, customers the rest."""
    t0 = time.perf_counter()
    params = params or StandardMDMTSPParams()
    rng = rng if rng is not None else np.random.default_rng(0)
    d = np.asarray(cost, dtype=np.float64)
    n_nodes = d.shape[0]
    if d.shape != (n_nodes, n_nodes) or not 1 <= n_depots <= n_nodes:
        raise ValueError(f"bad cost shape {d.shape} for {n_depots} depots")
    if not np.all(np.isfinite(d)):
        raise ValueError("the standard MDMTSP needs a finite cost matrix")
    deadline = None if params.time_limit_s is None else t0 + params.time_limit_s
    customers = np.arange(n_depots, n_nodes)
    routes: list[list[int]] = [[] for _ in range(n_depots)]
    if customers.size == 0:
        return MDMTSPSolution(routes, 0.0, 0)
    nearest = np.argmin(d[np.ix_(customers, np.arange(n_depots))], axis=1)
    for r in range(n_depots):
        members = customers[nearest == r]
        if members.size == 0:
            continue
        nodes = np.concatenate([[r], members])
        res = solve_tsp(d[np.ix_(nodes, nodes)], start=0, params=TSPParams(time_limit_s=None, kicks_per_node=2.0),
                        rng=rng)
        routes[r] = [int(nodes[i]) for i in res.order[1:]]
    _local_search(d, routes, deadline)
    cur = [list(rt) for rt in routes]
    cur_cost = routes_cost(d, cur)
    best, best_cost = [list(rt) for rt in cur], cur_cost
    n = customers.size
    ruin_max = max(params.ruin_min, int(round(params.ruin_max_fraction * n)))
    cust_d = d[np.ix_(customers, customers)]
    near = np.argsort(cust_d, axis=1, kind="stable")
    it = 0
    while True:
        if params.max_iterations is not None and it >= params.max_iterations:
            break
        now = time.perf_counter()
        if deadline is not None and now >= deadline:
            break
        it += 1
        if deadline is not None and params.time_limit_s:
            frac = min(1.0, (now - t0) / params.time_limit_s)
        else:
            frac = it / max(1, params.max_iterations or 1)
        cand = [list(rt) for rt in cur]
        k = int(rng.integers(params.ruin_min, min(ruin_max, n) + 1)) if n > params.ruin_min else n
        seed = int(rng.integers(n))
        if rng.random() < params.route_ruin_probability and sum(1 for rt in cand if rt) > 1:
            full = [r for r, rt in enumerate(cand) if rt]
            removed = list(cand[int(rng.choice(full))])
        else:
            removed = [int(customers[j]) for j in near[seed, :k]]
        gone = set(removed)
        cand = [[c for c in rt if c not in gone] for rt in cand]
        for c in rng.permutation(removed):
            _cheapest_insert(d, cand, int(c))
        _local_search(d, cand, deadline)
        cand_cost = routes_cost(d, cand)
        threshold = params.threshold_start * (1.0 - frac) * cur_cost
        if cand_cost < cur_cost + threshold:
            cur, cur_cost = cand, cand_cost
            if cand_cost < best_cost - 1e-9:
                best, best_cost = [list(rt) for rt in cand], cand_cost
    return MDMTSPSolution(best, routes_cost(d, best), it)
