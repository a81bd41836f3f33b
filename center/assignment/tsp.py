"""TSP over a cost matrix: closed tours and open paths (fixed start, free end).

Used for the per-robot task order after clustering (open path from the robot's end point) and by the
standard MDMTSP solver for its routes. Pure Python/NumPy, no native dependency:

1. nearest-neighbour construction (vectorised argmin per step);
2. local search with don't-look bits over K-nearest neighbour lists: 2-opt (both tour directions) and
   Or-opt (segments of 1..3 nodes moved next to a neighbour, either orientation);
3. iterated local search: a segment-local double-bridge kick, local search restarted only at the
   kicked nodes, kept when not worse. Runs until ``max_kicks`` or ``time_limit_s``, whichever first;
   with ``time_limit_s=None`` the result depends only on the seed (used inside the assigner so a
   planning round is reproducible).

An open path from ``start`` is solved as a closed tour with one dummy node that is free to reach from
``start`` and costs a constant penalty from every other node, so every improving move keeps the dummy
between ``start`` and the path's end. ``np.inf`` entries are replaced by a large finite cost.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["TSPParams", "TSPResult", "path_length", "solve_tsp", "tour_length"]


@dataclass(frozen=True)
class TSPParams:
    """Search settings; ``max_kicks=None`` scales the ILS with n (``kicks_per_node · n``)."""

    neighbours: int = 10
    max_kicks: int | None = None
    kicks_per_node: float = 8.0
    time_limit_s: float | None = 0.05
    kick_window: int = 50
    or_opt_max_len: int = 3

    def __post_init__(self) -> None:
        if self.neighbours < 2:
            raise ValueError(f"neighbours must be >= 2, got {self.neighbours}")
        if self.max_kicks is not None and self.max_kicks < 0:
            raise ValueError(f"max_kicks must be >= 0, got {self.max_kicks}")
        if self.kicks_per_node < 0:
            raise ValueError(f"kicks_per_node must be >= 0, got {self.kicks_per_node}")
        if self.time_limit_s is not None and self.time_limit_s < 0:
            raise ValueError(f"time_limit_s must be >= 0 or None, got {self.time_limit_s}")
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


def _double_bridge(tour: list[int], rng: np.random.Generator, window: int) -> tuple[list[int], list[int]]:
    """Segment-local double bridge: A B C D -> A C B D within a window from a random position."""
    n = len(tour)
    w = min(window, n)
    s = int(rng.integers(n))
    rot = tour[s:] + tour[:s]
    cuts = np.sort(rng.choice(np.arange(1, w), size=3, replace=False))
    a, b, c = (int(x) for x in cuts)
    new = rot[:a] + rot[b:c] + rot[a:b] + rot[c:]
    touched = [rot[a - 1], rot[a], rot[b - 1], rot[b], rot[c - 1], rot[c % n]]
    return new, touched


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
    deadline = None if params.time_limit_s is None else t0 + params.time_limit_s
    kicks = 0
    if n >= 8:
        while kicks < max_kicks:
            if deadline is not None and (kicks & 3) == 0 and time.perf_counter() >= deadline:
                break
            kicks += 1
            cand, touched = _double_bridge(tour, rng, params.kick_window)
            cpos = [0] * n
            for i, v in enumerate(cand):
                cpos[v] = i
            q = deque(dict.fromkeys(touched))
            act = [False] * n
            for v in q:
                act[v] = True
            ls.run(cand, cpos, q, act)
            cand_len = tour_length(work, cand)
            if cand_len <= cur_len + ls.eps:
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
