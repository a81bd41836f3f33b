"""Re-share the work left near a mission's end: every robot's unstarted tasks, re-assigned for the earliest finish.

Why: the task-flow only appends. A round gives its new tasks to the robots that asked, at the ends of
their paths, and never revisits what it gave before; near a mission's end one robot can hold a long queue
while the others run dry. The tail steal (``MissionCore._steal_tail``) then moves half of the longest queue
to a robot once it stands idle, one robot and one half at a time. On one large scene (seed 1) a
reconstructor was given eleven views in one round, four of them in a corner 22 m from the rest; as the
others ran dry they stole them piecemeal, and all four robots drove across the scene to that corner for
the last minute of the mission. Once a round finds no exploration task the work left is known: the
unstarted tasks of all robots, each robot free at the end of its task in progress. This module assigns
them for the least makespan (the time the last robot is done), then the least total time, by local search
from the current assignment (and from a greedy insertion), with the same rough per-task seconds the
mission's steal and fill estimates use. The mission adopts the result only when it finishes clearly
sooner (``MissionParams.tail_rebalance_min_gain_s``).

Pure NumPy and no transport: the mission builds the problem from its robots and the planning grid's
graph distances (``center/core/mission.py``: ``_rebalance``).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from protocol import Mode

from ..assignment.travel import leg_seconds


@dataclass(frozen=True)
class Legs:
    """How long driving between two places takes, per mode, and what a mode switch costs."""

    explorer_speed: float
    reconstructor_speed: float
    switch_s: float
    approach_m: float | None = None
    """A reconstructor's transit (``center/core/transit.py``): far routes driven arm tucked at explorer speed
    but for the last ``approach_m``; None: never."""

    def seconds(self, metres: np.ndarray, arriving_as: np.ndarray, mode: np.ndarray) -> np.ndarray:
        """Seconds to drive ``metres`` to a task run in ``mode`` (bool array: True = reconstructor) for a robot
        arriving in ``arriving_as`` (same encoding), switches included; arrays broadcast."""
        return leg_seconds(metres, arriving_as, mode, self.explorer_speed, self.reconstructor_speed,
                           self.switch_s, self.approach_m)


@dataclass(frozen=True)
class TailProblem:
    """The work left: ``R`` robots, ``T`` unstarted tasks.

    ``cost`` is (R+T, R+T) metres, each robot's start first (where its task in progress ends, or where it
    stands), then the tasks; ``np.inf`` = unreachable. ``start_s``: seconds before each robot is free
    there. ``current``: the tasks each robot holds now, in order (every task in exactly one list)."""

    cost: np.ndarray
    start_s: np.ndarray
    start_recon: np.ndarray
    """(R,) bool: the robot is a reconstructor when free."""
    task_recon: np.ndarray
    """(T,) bool: the task runs in reconstructor mode."""
    work_s: np.ndarray
    """(T,) seconds at each task's viewpoint."""
    current: list[list[int]]

    @property
    def robots(self) -> int:
        return len(self.start_s)

    @property
    def tasks(self) -> int:
        return len(self.work_s)


@dataclass(frozen=True)
class TailPlan:
    """Tasks per robot in order, with the finishing time of each robot (seconds from now)."""

    tours: list[list[int]]
    finish_s: np.ndarray

    @property
    def makespan(self) -> float:
        return float(self.finish_s.max()) if len(self.finish_s) else 0.0


_TOTAL_WEIGHT = 0.05
"""How much the robots' summed finishing times count against the makespan: ties in the makespan go to the
plan that frees the other robots sooner (for what the next rounds may bring), without trading makespan."""


def leg_matrix(problem: TailProblem, legs: Legs) -> np.ndarray:
    """(R+T, T) seconds from each node (a robot's start, then each task) to the start of each task's work."""
    r = problem.robots
    arriving = np.concatenate([problem.start_recon, problem.task_recon]).astype(bool)
    metres = np.asarray(problem.cost, dtype=np.float64)[:, r:]
    return legs.seconds(metres, arriving[:, None], problem.task_recon[None, :])


def tour_seconds(problem: TailProblem, leg: np.ndarray, robot: int, tour: list[int]) -> float:
    """When ``robot`` would be done with ``tour``, in seconds from now."""
    r = problem.robots
    total, prev = float(problem.start_s[robot]), robot
    for j in tour:
        total += leg[prev, j] + problem.work_s[j]
        prev = r + j
    return total


def evaluate(problem: TailProblem, leg: np.ndarray, tours: list[list[int]]) -> TailPlan:
    return TailPlan([list(t) for t in tours],
                    np.array([tour_seconds(problem, leg, i, t) for i, t in enumerate(tours)], dtype=np.float64))


def _score(finish: list[float]) -> float:
    return max(finish) + _TOTAL_WEIGHT * sum(finish)


def _others_max(finish: list[float], a: int, b: int) -> float:
    return max((f for i, f in enumerate(finish) if i != a and i != b), default=-np.inf)


def greedy_insertion(problem: TailProblem, leg: np.ndarray) -> list[list[int]]:
    """Tasks inserted one by one where they raise the score least, the farthest from every robot first."""
    r = problem.robots
    L = leg.tolist()
    work = problem.work_s.tolist()
    tours: list[list[int]] = [[] for _ in range(r)]
    finish = [float(x) for x in problem.start_s]
    nearest = np.min(leg[:r], axis=0) if r else np.zeros(problem.tasks)
    order = np.argsort(-np.where(np.isfinite(nearest), nearest, -1.0), kind="stable")
    for j in map(int, order):
        best: tuple[float, int, int, float] | None = None
        for i in range(r):
            rest_max = _others_max(finish, i, i)
            rest_sum = sum(finish) - finish[i]
            for pos, delta in _insertion_deltas(L, work, r, i, tours[i], j):
                f = finish[i] + delta
                s = max(rest_max, f) + _TOTAL_WEIGHT * (rest_sum + f)
                if s < np.inf and (best is None or s < best[0]):
                    best = (s, i, pos, delta)
        if best is None:
            return [list(t) for t in problem.current]  # a task no robot reaches: keep things as they are
        _, i, pos, delta = best
        tours[i].insert(pos, j)
        finish[i] += delta
    return tours


def _insertion_deltas(L: list[list[float]], work: list[float], r: int, robot: int, tour: list[int],
                      j: int) -> list[tuple[int, float]]:
    """(position, added seconds) for inserting task ``j`` at each position of ``robot``'s ``tour``."""
    nodes = [robot] + [r + t for t in tour]  # the node before each position
    row_j = L[r + j]
    out = []
    for pos, u in enumerate(nodes):
        added = L[u][j] + work[j]
        if pos < len(tour):  # j goes between u and the task now at pos
            added += row_j[tour[pos]] - L[u][tour[pos]]
        out.append((pos, added))
    return out


def _removal_delta(L: list[list[float]], work: list[float], r: int, robot: int, tour: list[int], pos: int) -> float:
    """Seconds saved by taking the task at ``pos`` out of ``robot``'s ``tour``."""
    j = tour[pos]
    u = robot if pos == 0 else r + tour[pos - 1]
    saved = L[u][j] + work[j]
    if pos + 1 < len(tour):
        v = tour[pos + 1]
        saved += L[r + j][v] - L[u][v]
    return saved


_MAX_SEGMENT = 3
"""The longest run of consecutive tasks the local search moves or exchanges in one step."""


def _slots(L: list[list[float]], work: list[float], r: int, robot: int, tour: list[int],
           max_segment: int) -> list[tuple[int, int, float, list[tuple[int, int, float]]]]:
    """Every run of up to ``max_segment`` consecutive tasks of ``tour`` (empty runs too, one per gap), as
    ``(start, length, seconds it costs there now, its orientations)``; an orientation is ``(first task, last
    task, seconds of its work and the legs within it)``, both ways round for runs of two or more. The cost
    there is the leg into the run, the run, and the leg out of it (for an empty run, the leg across the gap)."""
    n = len(tour)
    out = []
    for p in range(n + 1):
        u = robot if p == 0 else r + tour[p - 1]
        for k in range(0, min(max_segment, n - p) + 1):
            run = tour[p : p + k]
            v = tour[p + k] if p + k < n else None
            if k == 0:
                out.append((p, 0, L[u][v] if v is not None else 0.0, []))
                continue
            ways = []
            for seq in (run, run[::-1]) if k > 1 else (run,):
                inner = sum(work[t] for t in seq) + sum(L[r + a][b] for a, b in pairwise(seq))
                ways.append((seq[0], seq[-1], inner))
            now = L[u][run[0]] + ways[0][2] + (L[r + run[-1]][v] if v is not None else 0.0)
            out.append((p, k, now, ways))
    return out


def _placed(L: list[list[float]], r: int, u: int, v: int | None,
            ways: list[tuple[int, int, float]]) -> tuple[float, int]:
    """Seconds of putting a run (its cheaper orientation) between node ``u`` and task ``v`` (None: at the end),
    with that orientation's index; an empty run (no orientations) costs the leg from ``u`` to ``v``."""
    if not ways:
        return (L[u][v] if v is not None else 0.0), 0
    best, pick = np.inf, 0
    for w, (first, last, inner) in enumerate(ways):
        c = L[u][first] + inner + (L[r + last][v] if v is not None else 0.0)
        if c < best:
            best, pick = c, w
    return best, pick


def _best_exchange(L: list[list[float]], work: list[float], r: int, tours: list[list[int]], finish: list[float],
                   score: float, max_segment: int) -> tuple[float, int, list[int], int, list[int]] | None:
    """The best exchange of two runs between two robots (one of them may be empty: a run moved), either
    run either way round, that lowers the score: ``(score, a, a's new tour, b, b's new tour)`` or None.

    Why: moving one task at a time stalls where a robot must give up one task and take two others at once
    (a run of views around an object far from it, against one view next to it)."""
    total = sum(finish)
    slots = [_slots(L, work, r, i, t, max_segment) for i, t in enumerate(tours)]
    best: tuple[float, int, int, int, int, int, int] | None = None
    for a in range(r):
        for b in range(a + 1, r):
            others = _others_max(finish, a, b)
            base = total - finish[a] - finish[b]
            ta, tb = tours[a], tours[b]
            for ia, (pa, ka, now_a, ways_a) in enumerate(slots[a]):
                ua = a if pa == 0 else r + ta[pa - 1]
                va = ta[pa + ka] if pa + ka < len(ta) else None
                for ib, (pb, kb, now_b, ways_b) in enumerate(slots[b]):
                    if ka == 0 and kb == 0:
                        continue
                    ub = b if pb == 0 else r + tb[pb - 1]
                    vb = tb[pb + kb] if pb + kb < len(tb) else None
                    in_a, wa = _placed(L, r, ua, va, ways_b)
                    fa = finish[a] - now_a + in_a
                    if not fa < np.inf:
                        continue
                    in_b, wb = _placed(L, r, ub, vb, ways_a)
                    fb = finish[b] - now_b + in_b
                    s = max(others, fa, fb) + _TOTAL_WEIGHT * (base + fa + fb)
                    if s < score - 1e-6 and (best is None or s < best[0]):
                        best = (s, a, ia, wa, b, ib, wb)
    if best is None:
        return None
    s, a, ia, wa, b, ib, wb = best
    pa, ka, _, ways_a = slots[a][ia]
    pb, kb, _, ways_b = slots[b][ib]
    run_a = tours[a][pa : pa + ka]
    run_b = tours[b][pb : pb + kb]
    into_a = run_b[::-1] if kb > 1 and wa == 1 else run_b
    into_b = run_a[::-1] if ka > 1 and wb == 1 else run_a
    new_a = tours[a][:pa] + into_a + tours[a][pa + ka :]
    new_b = tours[b][:pb] + into_b + tours[b][pb + kb :]
    return s, a, new_a, b, new_b


def _best_move(L: list[list[float]], work: list[float], r: int, tours: list[list[int]], finish: list[float],
               score: float) -> tuple[float, int, int, int, int] | None:
    """The best move of one task anywhere (another robot, or another place in its own tour) that lowers the
    score: ``(score, robot, position, robot, position)`` or None."""
    best: tuple[float, int, int, int, int] | None = None
    total = sum(finish)
    for a, tour_a in enumerate(tours):
        for p in range(len(tour_a)):
            j = tour_a[p]
            fa = finish[a] - _removal_delta(L, work, r, a, tour_a, p)
            rest = tour_a[:p] + tour_a[p + 1 :]
            for b in range(r):
                # b's tour before the insertion, when it starts, and the finish of everyone but b
                if b == a:
                    target, start, others, base = rest, fa, _others_max(finish, a, a), total - finish[a]
                else:
                    target, start = tours[b], finish[b]
                    others = max(_others_max(finish, a, b), fa)
                    base = total - finish[a] - finish[b] + fa
                for q, added in _insertion_deltas(L, work, r, b, target, j):
                    if b == a and q == p:
                        continue  # back where it was
                    fb = start + added
                    s = max(others, fb) + _TOTAL_WEIGHT * (base + fb)
                    if s < score - 1e-6 and (best is None or s < best[0]):
                        best = (s, a, p, b, q)
    return best


def improve(problem: TailProblem, leg: np.ndarray, tours: list[list[int]], max_moves: int = 200,
            max_segment: int = _MAX_SEGMENT) -> list[list[int]]:
    """Best-improvement local search while a move lowers the score (makespan, then a little of the total):
    one task moved anywhere (another robot, or another place in its own tour); where no such move helps, a
    run of up to ``max_segment`` consecutive tasks moved to another robot or exchanged with such a run of
    another robot's, either way round (several times the work of a single-move step, so only then)."""
    r = problem.robots
    L = leg.tolist()
    work = problem.work_s.tolist()
    tours = [list(t) for t in tours]
    finish = [tour_seconds(problem, leg, i, t) for i, t in enumerate(tours)]
    score = _score(finish)
    for _ in range(max_moves):
        move = _best_move(L, work, r, tours, finish, score)
        if move is not None:
            _, a, p, b, q = move
            tours[b].insert(q, tours[a].pop(p))
        else:
            exchange = _best_exchange(L, work, r, tours, finish, score, max_segment)
            if exchange is None:
                break
            _, a, new_a, b, new_b = exchange
            tours[a], tours[b] = new_a, new_b
        finish[a] = tour_seconds(problem, leg, a, tours[a])
        finish[b] = tour_seconds(problem, leg, b, tours[b])
        score = _score(finish)
    return tours


def solve_tail(problem: TailProblem, legs: Legs, max_segment: int = _MAX_SEGMENT) -> tuple[TailPlan, TailPlan]:
    """(the current plan, the best plan found); the best is never worse than the current one. A current plan
    with a leg no route joins (a robot's queue already holds a task it cannot reach) has no finite makespan
    to improve on: it is returned as the best, unsearched (the mission leaves such paths to its reroutes).
    ``max_segment`` 0 searches single-task moves only (``improve``)."""
    leg = leg_matrix(problem, legs)
    current = evaluate(problem, leg, problem.current)
    if not np.isfinite(current.makespan):
        return current, current
    candidates = [improve(problem, leg, problem.current, max_segment=max_segment),
                  improve(problem, leg, greedy_insertion(problem, leg), max_segment=max_segment)]
    plans = [evaluate(problem, leg, t) for t in candidates]
    fair = [p for p in plans if p.makespan <= current.makespan] + [current]
    best = min(fair, key=lambda p: (_score(p.finish_s.tolist()), p.makespan))
    return current, best


def run_mode_is_recon(modes: list[Mode]) -> np.ndarray:
    return np.array([m is Mode.RECONSTRUCTOR for m in modes], dtype=bool)
