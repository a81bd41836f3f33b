"""TSP over a cost matrix: closed tours and open paths (fixed start, free end).

Used for the per-robot task order after clustering (open path from the robot's end point) and by the
standard MDMTSP solver for its routes. Pure Python/NumPy, no native dependency:

1. nearest-neighbour construction (vectorised argmin per step);
2. local search with don't-look bits over K-nearest neighbour lists: 2-opt (both tour directions) and
   Or-opt (segments of 1..3 nodes moved next to a neighbour, either orientation);
3. iterated local search: a segment-local double-bridge kick, local search restarted only at the
   kicked nodes, kept when not worse. Runs until ``max_kicks``, the time budget or ``stall_kicks_per_node
   · n`` kicks without improvement, whichever first; with ``time_limit_s=None`` the result depends only
   on the seed (used inside the assigner so a planning round is reproducible).

The time budget grows with n (``time_limit_s · max(1, n / time_ref_n) ** time_growth``): 40 ms is
enough for n <= 100 (TSPLIB gaps <= 0.6 %) while a280 needs ~0.3 s to get within 2 %. Instances with
n <= ``exact_max_n`` (most per-robot clusters of a mission round have 2..10 nodes) are solved exactly
by a Held--Karp DP vectorised per subset size, which takes well under a millisecond at n = 10 where
the ILS would spend several.

An open path from ``start`` is solved as a closed tour with one dummy node that is free to reach from
``start`` and costs a constant penalty from every other node, so every improving move keeps the dummy
between ``start`` and the path's end. ``np.inf`` entries are replaced by a large finite cost.
"""

from __future__ import annotations

import random
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["TSPParams", "TSPResult", "path_length", "solve_tsp", "tour_length"]


@dataclass(frozen=True)
class TSPParams:
    """Search settings.

    ``max_kicks=None`` scales the ILS with n (``kicks_per_node · n``). ``time_limit_s`` is the budget
    for n <= ``time_ref_n``; larger instances get ``(n / time_ref_n) ** time_growth`` times more
    (``time_growth=0`` makes it a flat budget). ``stall_kicks_per_node`` stops the ILS after that many
    kicks per node without improvement (``None``: never). ``exact_max_n``: Held--Karp up to this n
    (0 disables; the DP is O(2^n n^2), so keep it <= 13).
    """

    neighbours: int = 10
    max_kicks: int | None = None
    kicks_per_node: float = 8.0
    time_limit_s: float | None = 0.04
    time_ref_n: int = 100
    time_growth: float = 2.0
    stall_kicks_per_node: float | None = 3.0
    exact_max_n: int = 10
    kick_window: int = 50
    or_opt_max_len: int = 3

    def time_budget(self, n: int) -> float | None:
        """Seconds allowed for an instance of n nodes (None: unlimited)."""
        if self.time_limit_s is None:
            return None
        return self.time_limit_s * max(1.0, n / self.time_ref_n) ** self.time_growth

    def __post_init__(self) -> None:
        if self.neighbours < 2:
            raise ValueError(f"neighbours must be >= 2, got {self.neighbours}")
        if self.max_kicks is not None and self.max_kicks < 0:
            raise ValueError(f"max_kicks must be >= 0, got {self.max_kicks}")
        if self.kicks_per_node < 0:
            raise ValueError(f"kicks_per_node must be >= 0, got {self.kicks_per_node}")
        if self.time_limit_s is not None and self.time_limit_s < 0:
            raise ValueError(f"time_limit_s must be >= 0 or None, got {self.time_limit_s}")
        if self.time_ref_n < 1 or self.time_growth < 0:
            raise ValueError("time_ref_n must be >= 1 and time_growth >= 0")
        if self.stall_kicks_per_node is not None and self.stall_kicks_per_node <= 0:
            raise ValueError(f"stall_kicks_per_node must be > 0 or None, got {self.stall_kicks_per_node}")
        if not 0 <= self.exact_max_n <= 13:
            raise ValueError(f"exact_max_n must be in 0..13, got {self.exact_max_n}")
        if self.kick_window < 8:
            raise ValueError(f"kick_window must be >= 8, got {self.kick_window}")
        if not 1 <= self.or_opt_max_len <= 5:
            raise ValueError(f"or_opt_max_len must be in 1..5, got {self.or_opt_max_len}")


@dataclass(frozen=True)
class TSPResult:
    order: list[int]  # node indices; closed: a cycle starting at node ``start`` (or 0); open: starts at start
    length: float
    kicks: int


def tour_length(cost: np.ndarray, order: list[int] | np.ndarray) -> float:
    """Closed-tour length."""
    t = np.asarray(order, dtype=np.int64)
    if t.size < 2:
        return 0.0
    return float(cost[t, np.roll(t, -1)].sum())


def path_length(cost: np.ndarray, order: list[int] | np.ndarray) -> float:
    """Open-path length (no closing edge)."""
    t = np.asarray(order, dtype=np.int64)
    if t.size < 2:
        return 0.0
    return float(cost[t[:-1], t[1:]].sum())


def _finite(cost: np.ndarray) -> np.ndarray:
    c = np.asarray(cost, dtype=np.float64)
    fin = np.isfinite(c)
    if fin.all():
        return c
    big = (float(np.abs(c[fin]).max()) if fin.any() else 1.0) * (c.shape[0] + 1) * 10.0 + 1.0
    return np.where(fin, c, big)


def _held_karp(c: np.ndarray, start: int, closed: bool) -> list[int]:
    """Exact order from ``start`` (closed tour or open path) by DP over subsets of the other nodes.

    dp[mask, j] = shortest path from start through exactly the nodes of ``mask`` ending at j; one
    vectorised (masks, j, k) minimisation per subset size, parents kept for the backtrack.
    """
    n = c.shape[0]
    others = np.array([v for v in range(n) if v != start], dtype=np.int64)
    m = others.size
    full = (1 << m) - 1
    cc = c[np.ix_(others, others)]  # cc[k, j]: from k to j
    masks = np.arange(1 << m)
    bits = (masks[:, None] >> np.arange(m)[None, :]) & 1  # (2^m, m)
    pop = bits.sum(axis=1)
    dp = np.full((1 << m, m), np.inf)
    parent = np.full((1 << m, m), -1, dtype=np.int64)
    single = 1 << np.arange(m)
    dp[single, np.arange(m)] = c[start, others]
    for size in range(2, m + 1):
        layer = masks[pop == size]  # (L,)
        prev = layer[:, None] ^ single[None, :]  # (L, j): mask without j
        # cand[l, j, k] = dp[prev[l, j], k] + cc[k, j], valid when j in mask and k in mask \ {j}
        cand = dp[prev] + cc.T[None, :, :]
        inside = bits[prev].astype(bool)  # k in prev
        cand = np.where(inside, cand, np.inf)
        k_best = np.argmin(cand, axis=2)
        best = np.take_along_axis(cand, k_best[..., None], axis=2)[..., 0]
        has_j = bits[layer].astype(bool)
        dp[layer] = np.where(has_j, best, np.inf)
        parent[layer] = np.where(has_j, k_best, -1)
    final = dp[full] + (c[others, start] if closed else 0.0)
    j = int(np.argmin(final))
    mask = full
    rev = []
    while j >= 0:
        rev.append(int(others[j]))
        pj = int(parent[mask, j])
        mask ^= 1 << j
        j = pj
    return [start] + rev[::-1]


def _nearest_neighbour(c: np.ndarray, start: int) -> list[int]:
    n = c.shape[0]
    visited = np.zeros(n, dtype=bool)
    order = [start]
    visited[start] = True
    cur = start
    for _ in range(n - 1):
        row = np.where(visited, np.inf, c[cur])
        cur = int(np.argmin(row))
        visited[cur] = True
        order.append(cur)
    return order


class _LocalSearch:
    """2-opt + Or-opt with neighbour lists and don't-look bits on a list-based tour."""

    def __init__(self, c: np.ndarray, k: int, or_len: int) -> None:
        n = c.shape[0]
        self.n = n
        self.d: list[list[float]] = c.tolist()
        kk = min(k, n - 1)
        masked = c + np.diag(np.full(n, np.inf))
        nb = np.argpartition(masked, kk - 1, axis=1)[:, :kk]
        rows = np.arange(n)[:, None]
        nb = nb[rows, np.argsort(masked[rows, nb], axis=1, kind="stable")]
        self.nb: list[list[int]] = nb.tolist()
        self.or_len = or_len
        self.eps = 1e-9 * max(1.0, float(np.abs(c).max()))

    def run(self, tour: list[int], pos: list[int], queue: deque[int], active: list[bool]) -> float:
        """Improve ``tour`` in place; returns the total gain."""
        gain = 0.0
        while queue:
            t1 = queue.popleft()
            active[t1] = False
            while True:
                g, touched = self._improve(t1, tour, pos)
                if g <= 0.0:
                    break
                gain += g
                for v in touched:
                    if not active[v]:
                        active[v] = True
                        queue.append(v)
        return gain

    def _reverse(self, tour: list[int], pos: list[int], i: int, j: int) -> None:
        """Reverse tour positions i..j (cyclic, inclusive), choosing the shorter side."""
        n = self.n
        inner = (j - i) % n + 1
        if 2 * inner > n:  # reverse the complement instead: same cyclic tour
            i, j = (j + 1) % n, (i - 1) % n
            inner = n - inner
        for _ in range(inner // 2):
            a, b = tour[i], tour[j]
            tour[i], tour[j] = b, a
            pos[b], pos[a] = i, j
            i = i + 1 if i + 1 < n else 0
            j = j - 1 if j > 0 else n - 1

    def _improve(self, t1: int, tour: list[int], pos: list[int]) -> tuple[float, tuple[int, ...]]:
        d = self.d
        n = self.n
        eps = self.eps
        d1 = d[t1]
        p1 = pos[t1]
        # --- 2-opt, successor direction: edges (t1,t2),(t3,t4) -> (t1,t3),(t2,t4)
        t2 = tour[p1 + 1 if p1 + 1 < n else 0]
        d12 = d1[t2]
        for t3 in self.nb[t1]:
            g1 = d12 - d1[t3]
            if g1 <= eps:
                break
            p3 = pos[t3]
            t4 = tour[p3 + 1 if p3 + 1 < n else 0]
            if t3 == t2 or t4 == t1:
                continue
            delta = g1 + d[t3][t4] - d[t2][t4]
            if delta > eps:
                self._reverse(tour, pos, pos[t2], p3)
                return delta, (t1, t2, t3, t4)
        # --- 2-opt, predecessor direction: edges (t2,t1),(t4,t3) -> (t3,t1),(t4,t2)
        t2 = tour[p1 - 1]
        d12 = d1[t2]
        for t3 in self.nb[t1]:
            g1 = d12 - d1[t3]
            if g1 <= eps:
                break
            p3 = pos[t3]
            t4 = tour[p3 - 1]
            if t3 == t2 or t4 == t1:
                continue
            delta = g1 + d[t3][t4] - d[t2][t4]
            if delta > eps:
                self._reverse(tour, pos, p3, pos[t2])
                return delta, (t1, t2, t3, t4)
        # --- Or-opt: move a segment that starts or ends at t1
        if n < 5:
            return 0.0, ()
        for length in range(1, min(self.or_len, n - 3) + 1):
            for forward in (True, False):
                if length == 1 and not forward:
                    continue
                if forward:
                    ps = p1
                else:
                    ps = (p1 - length + 1) % n
                pe = (ps + length - 1) % n
                s_first, s_last = tour[ps], tour[pe]
                prev, nxt = tour[ps - 1], tour[pe + 1 if pe + 1 < n else 0]
                remove = d[prev][s_first] + d[s_last][nxt] - d[prev][nxt]
                if remove <= eps:
                    continue
                res = self._best_insert(tour, pos, ps, length, s_first, s_last, remove)
                if res is not None:
                    delta, c, e, reverse = res
                    self._move_segment(tour, pos, ps, length, c, e, reverse)
                    return delta, (prev, nxt, s_first, s_last, c, e)
        return 0.0, ()

    def _best_insert(
        self, tour: list[int], pos: list[int], ps: int, length: int, s_first: int, s_last: int, remove: float
    ) -> tuple[float, int, int, bool] | None:
        d = self.d
        n = self.n
        eps = self.eps
        in_seg = {tour[(ps + k) % n] for k in range(length)}
        for end, other in ((s_first, s_last), (s_last, s_first)):
            de = d[end]
            for c in self.nb[end]:
                dc = de[c]
                if dc >= remove - eps:
                    break
                if c in in_seg:
                    continue
                pc = pos[c]
                for e in (tour[pc + 1 if pc + 1 < n else 0], tour[pc - 1]):
                    if e in in_seg:
                        continue
                    delta = remove - (dc + d[other][e] - d[c][e])
                    if delta > eps:
                        # orientation: c-end ... other-e
                        return delta, c, e, end == s_last
        return None

    def _move_segment(
        self, tour: list[int], pos: list[int], ps: int, length: int, c: int, e: int, reverse: bool
    ) -> None:
        """Place the segment (positions ps..ps+length-1) between adjacent nodes c and e.

        ``reverse`` False: c - s_first ... s_last - e; True: c - s_last ... s_first - e.
        """
        n = self.n
        seg = [tour[(ps + k) % n] for k in range(length)]
        rest = [tour[(ps + length + k) % n] for k in range(n - length)]
        if reverse:
            seg.reverse()
        ic = rest.index(c)
        ie = ic + 1 if ic + 1 < len(rest) else 0
        if rest[ie] == e:  # e follows c in rest: insert after c
            new = rest[: ic + 1] + seg + rest[ic + 1 :]
        else:  # e precedes c: the segment goes e - ... - c, so reverse it
            seg.reverse()
            new = rest[:ic] + seg + rest[ic:]
        tour[:] = new
        for i, v in enumerate(new):
            pos[v] = i


def _double_bridge(
    tour: list[int], d: list[list[float]], rnd: random.Random, window: int
) -> tuple[list[int], list[int], float]:
    """Segment-local double bridge: A B C D -> A C B D within a window from a random position.

    Returns the new tour, the six endpoint nodes (to restart the local search at) and the length change,
    so the ILS never recomputes a tour length (that O(n) NumPy call was ~10 % of a kick).
    """
    n = len(tour)
    w = min(window, n)
    s = rnd.randrange(n)
    rot = tour[s:] + tour[:s]
    a, b, c = sorted(rnd.sample(range(1, w), 3))
    new = rot[:a] + rot[b:c] + rot[a:b] + rot[c:]
    pa, fa, pb, fb, pc, fc = rot[a - 1], rot[a], rot[b - 1], rot[b], rot[c - 1], rot[c % n]
    delta = d[pa][fb] + d[pc][fa] + d[pb][fc] - d[pa][fa] - d[pb][fb] - d[pc][fc]
    return new, [pa, fa, pb, fb, pc, fc], delta


def solve_tsp(
    cost: np.ndarray,
    *,
    start: int | None = None,
    closed: bool = True,
    params: TSPParams | None = None,
    rng: np.random.Generator | None = None,
) -> TSPResult:
    """Shortest closed tour (``closed=True``) or open path from ``start`` (``closed=False``).

    The returned order starts at ``start`` (default node 0). Lengths are under the given (possibly
    inf-containing) matrix.
    """
    t0 = time.perf_counter()
    params = params or TSPParams()
    rng = rng if rng is not None else np.random.default_rng(0)
    cost = np.asarray(cost, dtype=np.float64)
    n0 = cost.shape[0]
    if cost.shape != (n0, n0):
        raise ValueError(f"cost must be square, got {cost.shape}")
    if start is None:
        start = 0
    if n0 and not 0 <= start < n0:
        raise ValueError(f"start {start} out of range for {n0} nodes")
    if not closed and start is None:
        raise ValueError("an open path needs a start node")
    measure = tour_length if closed else path_length
    if n0 <= 3:
        order = [start] + [i for i in range(n0) if i != start]
        if not closed and n0 == 3:
            alt = [order[0], order[2], order[1]]
            if path_length(cost, alt) < path_length(cost, order):
                order = alt
        return TSPResult(order, measure(cost, order), 0)
    c = _finite(cost)
    if n0 <= params.exact_max_n:
        order = _held_karp(c, start, closed)
        return TSPResult(order, measure(cost, order), 0)
    if closed:
        work = c
    else:  # dummy node n0: free from start, constant penalty elsewhere
        penalty = float(c.max()) * (n0 + 1) * 2.0 + 1.0
        work = np.full((n0 + 1, n0 + 1), penalty)
        work[:n0, :n0] = c
        work[n0, n0] = 0.0
        work[start, n0] = work[n0, start] = 0.0
    n = work.shape[0]
    order = _nearest_neighbour(work, start)
    if not closed:  # NN from start ends anywhere; move the dummy next to start (before it)
        order.remove(n0)
        order = [n0] + order
    ls = _LocalSearch(work, params.neighbours, params.or_opt_max_len)
    tour = list(order)
    pos = [0] * n
    for i, v in enumerate(tour):
        pos[v] = i
    active = [True] * n
    ls.run(tour, pos, deque(tour), active)
    cur_len = tour_length(work, tour)
    max_kicks = params.max_kicks if params.max_kicks is not None else int(params.kicks_per_node * n)
    budget = params.time_budget(n0)
    deadline = None if budget is None else t0 + budget
    stall_max = None if params.stall_kicks_per_node is None else max(16, int(params.stall_kicks_per_node * n))
    rnd = random.Random(int(rng.integers(2**63)))  # stdlib sampling: ~10x cheaper per kick than Generator.choice
    kicks = 0
    stall = 0
    if n >= 8:
        while kicks < max_kicks:
            if deadline is not None and (kicks & 3) == 0 and time.perf_counter() >= deadline:
                break
            if stall_max is not None and stall >= stall_max:
                break
            kicks += 1
            stall += 1
            cand, touched, kick_delta = _double_bridge(tour, ls.d, rnd, params.kick_window)
            cpos = [0] * n
            for i, v in enumerate(cand):
                cpos[v] = i
            q = deque(dict.fromkeys(touched))
            act = [False] * n
            for v in q:
                act[v] = True
            cand_len = cur_len + kick_delta - ls.run(cand, cpos, q, act)
            if cand_len <= cur_len + ls.eps:
                if cand_len < cur_len - ls.eps:
                    stall = 0
                tour, pos, cur_len = cand, cpos, cand_len
    i = tour.index(start)
    out = tour[i:] + tour[:i]
    if not closed:
        if out[-1] == n0:
            out = out[:-1]
        else:  # dummy right after start: walk the other way
            out = [start] + out[1:][::-1]
            out = [v for v in out if v != n0]
    return TSPResult(out, measure(cost, out), kicks)
