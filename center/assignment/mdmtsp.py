"""The paper's modified MDMTSP assigner (Algorithm 1, section 5 of Dong et al. / TOG 2022).

Per planning round: split the robots into explorers and reconstructors, cluster each mode's tasks among
that mode's robots, order each cluster as an open path from the robot's end point, then cut long legs.

1. **Initial mode split** by the task-type proportion, at least one robot per mode when both kinds
   exist. Which robots get which mode is random (seeded) as in the paper, except that robots whose
   current mode matches are preferred (fewer mode switches -- our choice, the paper does not say).
2. **Initial clustering**: k-means seeded at the robots' end positions (graph metric: a cluster's
   centre is its medoid), each task to the nearest same-mode centre.
3. **Simulated annealing over the mode assignment** with the two moves *exchange* (swap the modes of
   one explorer and one reconstructor) and *reassign* (change the mode of one robot of the larger
   group). Each step clusters each mode's tasks with a capacity-weighted GMM: every robot's
   likelihood is multiplied by ``exp(-capacity_gain · (load_r - C) / max(C, 1))``, load_r = its soft
   task count + its unfinished tasks, C the mean load of equation 3. A step is accepted on
   ``w_distance · E'_d + w_capacity · E_c`` (E'_d: task->centroid + centroid->robot end, each as the
   robot's travel seconds in that mode -- its speed, and for a reconstructor that transits far routes
   arm tucked, explorer speed for all but the last approach, ``RobotSlot.travel_seconds``; the robot's own
   leg pays a mode switch when it arrives in the other mode; E_c:
   equation 3 over all robots).
   After the SA, a greedy **move search** on the same energy (:meth:`_Evaluator.refine`, our addition):
   tasks move to a same-mode robot with a lighter load, one or several at once, while that lowers the
   energy, since the GMM cannot give a task to a robot far from every task (an empty component's sigma is
   its minimum).
4. **TSP per cluster** as an open path from the robot's end point (:func:`~.tsp.solve_tsp`): exact
   (Held--Karp) up to 10 nodes, otherwise ILS stopped after ``tsp_stall_kicks_per_node · n`` kicks
   without improvement (TSP was ~70 % of a 4 robot / 60 task round before).
5. **Travel-energy cutoff**: in each new path, the first leg at index >= ``cutoff_from_index``
   (index 0 = robot end -> first new task) longer than ``max_leg_m`` is removed with all later tasks.

Travel distances are the problem's cost matrix (graph distances); the centroid ω_r of a cluster is
its weighted medoid (the member task minimising the summed distance to the others), since a mean
point is not a graph node. Tasks unreachable (inf) from every robot are dropped up front; a task whose
mode's robots all fail to reach it is dropped after the split, and the SA weighs each such task above any
drive or load imbalance (``_Evaluator.drop_penalty``), so that it prefers the splits that reach more tasks.
Deterministic for a seed: the SA runs a fixed number of steps; ``time_budget_s`` only stops it early on a
slow machine.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from protocol import Mode

from ..params_mapping import params_from_mapping
from .base import Assignment, AssignmentProblem
from .tsp import TSPParams, solve_tsp

__all__ = ["MDMTSPAssigner", "MDMTSPParams", "capacity_energy", "initial_modes"]


@dataclass(frozen=True)
class MDMTSPParams:
    """Weights and search settings of the modified MDMTSP solver (defaults are not instance-tuned)."""

    w_distance: float = 1.0
    w_capacity: float = 1.0
    capacity_gain: float = 1.0
    sa_iterations: int = 60
    sa_t0_fraction: float = 0.05  # initial temperature as a fraction of the initial energy
    sa_cooling: float = 0.93
    kmeans_iterations: int = 5
    gmm_iterations: int = 6
    gmm_min_sigma_m: float = 0.5
    refine_batch: int = 8  # most tasks one move of the search after the GMM hands over (0: no search)
    refine_task_flow: bool = False
    """The move search on task-flow rounds too, not only on synchronous ones (``AssignmentProblem.synchronous``).
    Off: in the task-flow an uneven round is evened out by the next one a robot running low asks for, and
    handing tasks to a far robot to even the counts only adds driving: Ours on medium seeds 0-19 took 4.52
    min with it against 4.30 without (D-C 239 against 224 m; not significant alone, p 0.35, but small seeds
    0-19 too were 2.2 % slower with it in session 23), while the synchronous NoFlow took 26 % less time with it
    (BENCHMARKS.md, sessions 23 and 25)."""
    max_leg_m: float = 8.0
    cutoff_from_index: int = 2
    prefer_current_mode: bool = True
    tsp_kicks_per_node: float = 6.0
    tsp_stall_kicks_per_node: float = 1.5  # clusters are small: the ILS converges in a few kicks
    time_budget_s: float = 1.5

    def __post_init__(self) -> None:
        for name in ("w_distance", "w_capacity", "capacity_gain"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.sa_iterations < 0 or self.kmeans_iterations < 0 or self.gmm_iterations < 0:
            raise ValueError("iteration counts must be >= 0")
        if not 0 < self.sa_cooling <= 1:
            raise ValueError(f"sa_cooling must be in (0, 1], got {self.sa_cooling}")
        if self.sa_t0_fraction < 0:
            raise ValueError(f"sa_t0_fraction must be >= 0, got {self.sa_t0_fraction}")
        if self.gmm_min_sigma_m <= 0:
            raise ValueError(f"gmm_min_sigma_m must be > 0, got {self.gmm_min_sigma_m}")
        if not self.max_leg_m > 0:
            raise ValueError(f"max_leg_m must be > 0 (use inf to disable), got {self.max_leg_m}")
        if self.refine_batch < 0:
            raise ValueError(f"refine_batch must be >= 0, got {self.refine_batch}")
        if self.cutoff_from_index < 0:
            raise ValueError(f"cutoff_from_index must be >= 0, got {self.cutoff_from_index}")
        if not self.tsp_stall_kicks_per_node > 0:
            raise ValueError(f"tsp_stall_kicks_per_node must be > 0, got {self.tsp_stall_kicks_per_node}")
        if self.tsp_kicks_per_node < 0:
            raise ValueError(f"tsp_kicks_per_node must be >= 0, got {self.tsp_kicks_per_node}")
        if not self.time_budget_s > 0:
            raise ValueError(f"time_budget_s must be > 0, got {self.time_budget_s}")

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> MDMTSPParams:
        """Build from a config mapping; unknown keys are an error (typos must not pass silently)."""
        return params_from_mapping(cls, data, "MDMTSP")


def capacity_energy(new_counts: np.ndarray, remaining: np.ndarray) -> float:
    """E_c of equation 3: sum_r (|T_r| + |T_rest_r| - C)^2 with C the mean of the loads."""
    load = np.asarray(new_counts, dtype=np.float64) + np.asarray(remaining, dtype=np.float64)
    if load.size == 0:
        return 0.0
    return float(((load - load.mean()) ** 2).sum())


def initial_modes(
    robot_modes: list[Mode], n_exp: int, n_rec: int, rng: np.random.Generator, prefer_current: bool = True
) -> np.ndarray:
    """Initial explorer flags: the explorer count follows the task proportion (>= 1 per present kind).

    Robots are drawn at random (seeded); with ``prefer_current`` those already in explorer mode are
    drawn first as explorers (and reconstructors likewise), so fewer robots switch.
    """
    r = len(robot_modes)
    if r == 0:
        return np.zeros(0, dtype=bool)
    if n_rec == 0:
        return np.ones(r, dtype=bool)
    if n_exp == 0:
        return np.zeros(r, dtype=bool)
    if r == 1:
        cur = robot_modes[0] == Mode.EXPLORER
        return np.array([cur if prefer_current else n_exp >= n_rec])
    k = int(round(r * n_exp / (n_exp + n_rec)))
    k = min(max(k, 1), r - 1)
    noise = rng.random(r)
    is_exp = np.array([m == Mode.EXPLORER for m in robot_modes])
    key = noise - (2.0 * is_exp if prefer_current else 0.0)  # current explorers first
    flags = np.zeros(r, dtype=bool)
    flags[np.argsort(key, kind="stable")[:k]] = True
    return flags


class _Evaluator:
    """Clusters the tasks for a given mode assignment and scores it (cached per assignment)."""

    def __init__(self, problem: AssignmentProblem, keep: np.ndarray, params: MDMTSPParams) -> None:
        self.p = params
        r = len(problem.robots)
        self.r = r
        cost = np.asarray(problem.cost, dtype=np.float64)
        self.task_idx = np.flatnonzero(keep)  # indices into problem.tasks
        t_nodes = r + self.task_idx
        self.d_rt = cost[np.ix_(np.arange(r), t_nodes)]  # (R, T)
        self.d_tt = cost[np.ix_(t_nodes, t_nodes)]  # (T, T)
        fin = np.isfinite(self.d_tt)
        # "unreachable" stands in as 10x the longest finite distance, robots' legs included (from the
        # task distances alone, one tight cluster of tasks capped a robot 10 m away at ~1 m)
        both = np.concatenate([self.d_tt[fin], self.d_rt[np.isfinite(self.d_rt)]])
        big = (float(both.max()) if both.size else 1.0) * 10.0 + 1.0
        self.d_tt_f = np.where(fin, self.d_tt, big)
        self.big = big
        self.is_exp_task = np.array([problem.tasks[i].run_mode == Mode.EXPLORER for i in self.task_idx], dtype=bool)
        self.remaining = np.array([rb.remaining for rb in problem.robots], dtype=np.float64)
        self.speed = {
            m: np.array([max(float(rb.speeds.get(m, 1.0)), 1e-6) for rb in problem.robots]) for m in Mode
        }
        self.robots = problem.robots
        # a task left without an owner by a mode split (its mode's robots all fail to reach it) costs more
        # than any drive and any load imbalance another split could bring: without it, the split that drops
        # every task scored best (no drive, even loads) and three hungry robots got nothing for 4 s
        slowest = min(float(v.min()) for v in self.speed.values())
        n_total = float(self.task_idx.size + self.remaining.sum())
        self.drop_penalty = self.p.w_distance * big / slowest + self.p.w_capacity * (2.0 * n_total + 1.0) + 1.0
        self.cache: dict[tuple[bool, ...], tuple[float, np.ndarray]] = {}

    def dropped_cost(self, owner: np.ndarray) -> float:
        """What a split pays for the tasks it leaves without an owner (``owner`` -1)."""
        return self.drop_penalty * float((owner < 0).sum())

    def _medoids(self, weights: np.ndarray, tasks: np.ndarray) -> np.ndarray:
        """Weighted medoid per component: argmin_t' sum_t w[t, c] d(t, t') over member tasks."""
        sub = self.d_tt_f[np.ix_(tasks, tasks)]
        return tasks[np.argmin(weights.T @ sub, axis=1)]

    def cluster(self, flags: np.ndarray) -> np.ndarray:
        """Owner robot per kept task (-1: no robot of its mode reaches it)."""
        owner = np.full(self.task_idx.size, -1, dtype=np.int64)
        n_total = self.task_idx.size + self.remaining.sum()
        c_mean = n_total / max(self.r, 1)
        for mode_exp in (True, False):
            robots = np.flatnonzero(flags == mode_exp)
            tasks = np.flatnonzero(self.is_exp_task == mode_exp)
            if tasks.size == 0 or robots.size == 0:
                continue
            mode = Mode.EXPLORER if mode_exp else Mode.RECONSTRUCTOR
            owner[tasks] = self._cluster_mode(robots, tasks, mode, c_mean)
        return owner

    def _seconds(self, metres: np.ndarray, robots: np.ndarray, mode: Mode) -> np.ndarray:
        """Travel seconds of ``metres`` (T, K) for each robot's column (its speed, and transit, in ``mode``)."""
        return np.stack([self.robots[int(rb)].travel_seconds(metres[:, k], mode) for k, rb in enumerate(robots)],
                        axis=1)

    def _cluster_mode(self, robots: np.ndarray, tasks: np.ndarray, mode: Mode, c_mean: float) -> np.ndarray:
        speed = self.speed[mode][robots]
        d_robot = self.d_rt[np.ix_(robots, tasks)].T  # (T, K)
        reach = np.isfinite(d_robot)
        ok = reach.any(axis=1)
        # k-means seeded at the robots' end points (graph metric, medoid centres)
        dist = np.where(reach, d_robot, np.inf)
        hard = np.argmin(dist, axis=1)
        centre_d = d_robot
        for _ in range(self.p.kmeans_iterations):
            w = np.zeros((tasks.size, robots.size))
            w[np.arange(tasks.size)[ok], hard[ok]] = 1.0
            med = self._medoids(w, tasks)
            centre_d = np.where(w.sum(axis=0)[None, :] > 0, self.d_tt_f[np.ix_(tasks, med)], d_robot)
            dist = np.where(reach, centre_d, np.inf)
            new = np.argmin(dist, axis=1)
            if np.array_equal(new, hard):
                break
            hard = new
        # capacity-weighted GMM (soft), started from the k-means partition
        resp = np.zeros((tasks.size, robots.size))
        resp[np.arange(tasks.size)[ok], hard[ok]] = 1.0
        rem = self.remaining[robots]
        for _ in range(self.p.gmm_iterations):
            nk = resp.sum(axis=0)
            med = self._medoids(resp, tasks)
            centre_d = np.where(nk[None, :] > 1e-9, self.d_tt_f[np.ix_(tasks, med)], d_robot)
            tdist = self._seconds(np.where(reach, np.minimum(centre_d, self.big), 0.0), robots, mode)
            var = (resp * tdist**2).sum(axis=0) / np.maximum(nk, 1e-9)
            sigma_t = np.maximum(np.sqrt(var), self.p.gmm_min_sigma_m / speed)
            pi = np.maximum(nk, 1e-3) / max(nk.sum(), 1e-3)
            load = nk + rem
            cap = -self.p.capacity_gain * (load - c_mean) / max(c_mean, 1.0)
            logl = np.log(pi)[None, :] - np.log(sigma_t)[None, :] - 0.5 * (tdist / sigma_t[None, :]) ** 2 + cap[None, :]
            logl = np.where(reach, logl, -np.inf)
            mx = np.max(np.where(ok[:, None], logl, 0.0), axis=1, keepdims=True)
            e = np.where(reach, np.exp(logl - mx), 0.0)
            resp = e / np.maximum(e.sum(axis=1, keepdims=True), 1e-300)
        owner_local = np.where(ok, np.argmax(np.where(reach, resp, -1.0), axis=1), -1)
        return np.where(owner_local >= 0, robots[np.maximum(owner_local, 0)], -1)

    def cluster_cost(self, rb: int, members: np.ndarray, run_exp: bool) -> float:
        """E'_d of one robot's cluster: its tasks to their medoid plus the medoid to the robot's end point, as
        the robot's travel seconds in the cluster's mode; the robot's own leg pays a mode switch when it
        arrives in the other mode (and a reconstructor's transit one switch less when it arrives an explorer)."""
        if members.size == 0:
            return 0.0
        members = np.sort(members)  # a tie between medoids goes to the lowest index, whatever the order given
        med = members[np.argmin(self.d_tt_f[np.ix_(members, members)].sum(axis=0))]
        mode = Mode.EXPLORER if run_exp else Mode.RECONSTRUCTOR
        slot = self.robots[rb]
        e_d = float(slot.travel_seconds(self.d_tt_f[members, med], mode).sum())
        return e_d + float(slot.travel_seconds(np.array(min(self.d_rt[rb, med], self.big)), mode, slot.mode))

    def refine(self, owner: np.ndarray, flags: np.ndarray, deadline: float = math.inf) -> np.ndarray:
        """Hand tasks between same-mode robots while that lowers ``w_distance · E'_d + w_capacity · E_c``.

        The capacity-weighted GMM cannot hand a task to a robot far from every task: an empty cluster's
        component sits at the robot with the smallest sigma, so its likelihood there (-0.5 (13 s / 0.8 s)^2
        for a robot 13 s away) outweighs any capacity factor, and a round of eight views went to one robot
        while three idle ones waited (NoFlow, medium seed 0). The energy the SA weighs does prefer the split;
        this greedy descent on it finds it. A move hands robot b the j tasks of robot a whose moving alone
        would add least to E'_d, j = 1 .. ``refine_batch``: the first task to a far robot pays the whole
        drive there, so single-task moves alone stop short of a split that several at once reach. E_c
        changes by 2 j (L_b - L_a + j) (the total load stays), so only moves with j < L_a - L_b are tried:
        shorter drives at even loads are the k-means' and the GMM's work, and a balanced round costs no
        search. Each move is scored exactly (both clusters'
        medoids recomputed); the best one is made, until none lowers the energy or at ``deadline``."""
        batch = self.p.refine_batch
        if batch == 0 or self.r < 2:
            return owner
        owner = owner.copy()
        mode_of = np.asarray(flags, dtype=bool)
        load = np.bincount(owner[owner >= 0], minlength=self.r).astype(np.float64) + self.remaining
        members = [np.flatnonzero(owner == rb) for rb in range(self.r)]
        cost = np.array([self.cluster_cost(rb, members[rb], bool(mode_of[rb])) for rb in range(self.r)])
        without: list[dict[int, float]] = [{} for _ in range(self.r)]
        with_: list[dict[int, float]] = [{} for _ in range(self.r)]
        for _ in range(int((owner >= 0).sum())):
            if time.perf_counter() >= deadline:
                break
            best: tuple[float, int, int, np.ndarray, float, float] | None = None
            for a in range(self.r):
                if members[a].size == 0:
                    continue
                for b in np.flatnonzero((mode_of == mode_of[a]) & (load < load[a] - 1.0)):
                    b = int(b)
                    if time.perf_counter() >= deadline:
                        return owner
                    cand = members[a][np.isfinite(self.d_rt[b, members[a]])]  # only tasks b's robot reaches
                    # ranked by what handing each alone over would change in E'_d (exact; a cluster's cost
                    # without / with one task is cached until a move changes that cluster)
                    for t in cand:
                        t = int(t)
                        if t not in without[a]:
                            without[a][t] = self.cluster_cost(a, members[a][members[a] != t], bool(mode_of[a]))
                        if t not in with_[b]:
                            with_[b][t] = self.cluster_cost(b, np.append(members[b], t), bool(mode_of[b]))
                    alone = np.array([without[a][int(t)] + with_[b][int(t)] for t in cand])
                    ranked = cand[np.argsort(alone, kind="stable")]
                    for j in range(1, min(batch, int(load[a] - load[b]) - 1, ranked.size) + 1):
                        give = ranked[:j]
                        new_a = self.cluster_cost(a, np.setdiff1d(members[a], give), bool(mode_of[a]))
                        new_b = self.cluster_cost(b, np.concatenate([members[b], give]), bool(mode_of[b]))
                        d_e_c = 2.0 * j * (load[b] - load[a] + j)
                        delta = self.p.w_distance * (new_a + new_b - cost[a] - cost[b]) + self.p.w_capacity * d_e_c
                        if delta < -1e-9 and (best is None or delta < best[0]):
                            best = (delta, a, b, give, new_a, new_b)
            if best is None:
                break
            _, a, b, give, new_a, new_b = best
            owner[give] = b
            members[a] = np.setdiff1d(members[a], give)
            members[b] = np.concatenate([members[b], give])
            cost[a], cost[b] = new_a, new_b
            load[a] -= give.size
            load[b] += give.size
            without[a], with_[a], without[b], with_[b] = {}, {}, {}, {}
        return owner

    def score(self, owner: np.ndarray, flags: np.ndarray) -> float:
        """``w_distance · E'_d + w_capacity · E_c`` of an owner per task, plus ``drop_penalty`` per dropped task."""
        counts = np.bincount(owner[owner >= 0], minlength=self.r).astype(np.float64)
        e_d = sum(self.cluster_cost(int(rb), np.flatnonzero(owner == rb), bool(flags[rb]))
                  for rb in np.flatnonzero(counts > 0))
        # tasks this split leaves without an owner leave E_c's loads and pay ``drop_penalty`` each
        e = self.p.w_distance * e_d + self.p.w_capacity * capacity_energy(counts, self.remaining)
        return e + self.dropped_cost(owner)

    def energy(self, flags: np.ndarray) -> tuple[float, np.ndarray]:
        """The SA's energy of a mode split: its GMM clustering's :meth:`score` (cached per split)."""
        key = tuple(bool(f) for f in flags)
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        owner = self.cluster(flags)
        e = self.score(owner, flags)
        self.cache[key] = (e, owner)
        return e, owner


def _sa_neighbour(flags: np.ndarray, rng: np.random.Generator) -> np.ndarray | None:
    """Exchange (swap one explorer's and one reconstructor's modes) or reassign (larger group -> other)."""
    exp, rec = np.flatnonzero(flags), np.flatnonzero(~flags)
    new = flags.copy()
    can_reassign = max(exp.size, rec.size) >= 2
    if rng.random() < 0.5 or not can_reassign:
        if exp.size == 0 or rec.size == 0:
            return None
        i, j = int(rng.choice(exp)), int(rng.choice(rec))
        new[i], new[j] = False, True
    else:
        group = exp if exp.size > rec.size else rec if rec.size > exp.size else (exp if rng.random() < 0.5 else rec)
        i = int(rng.choice(group))
        new[i] = not new[i]
    return new


def cut_long_legs(cost: np.ndarray, nodes: list[int], max_leg: float, from_index: int) -> int:
    """Number of tasks kept in the path ``nodes`` (node 0 = robot end): the first leg i >= from_index
    longer than ``max_leg`` (or unreachable) is dropped with everything after it."""
    for i in range(len(nodes) - 1):
        leg = cost[nodes[i], nodes[i + 1]]
        if not np.isfinite(leg) or (i >= from_index and leg > max_leg):
            return i
    return len(nodes) - 1


class MDMTSPAssigner:
    """Algorithm 1 of the paper as an :class:`~.base.Assigner` (registered as ``"mdmtsp"``)."""

    name = "mdmtsp"

    def __init__(self, params: MDMTSPParams | None = None, seed: int = 0) -> None:
        self.params = params or MDMTSPParams()
        self.seed = seed
        self.last_stats: dict[str, Any] = {}

    def assign(self, problem: AssignmentProblem) -> Assignment:
        t0 = time.perf_counter()
        p = self.params
        rng = np.random.default_rng(self.seed)
        robots = problem.robots
        r = len(robots)
        tours: dict[str, list[int]] = {rb.id: [] for rb in robots}
        n_tasks = len(problem.tasks)
        if r == 0 or n_tasks == 0:
            return Assignment(tours)
        cost = np.asarray(problem.cost, dtype=np.float64)
        keep = np.isfinite(cost[:r, r:]).any(axis=0)
        if not keep.any():
            return Assignment(tours)
        ev = _Evaluator(problem, keep, p)
        n_exp = int(ev.is_exp_task.sum())
        n_rec = int(ev.is_exp_task.size - n_exp)
        flags = initial_modes([rb.mode for rb in robots], n_exp, n_rec, rng, p.prefer_current_mode)
        energy, owner = ev.energy(flags)
        best_flags, best_e, best_owner = flags, energy, owner
        sa_deadline = t0 + 0.6 * p.time_budget_s
        steps = 0
        if n_exp and n_rec and r >= 2:
            temp = p.sa_t0_fraction * max(energy - ev.dropped_cost(owner), 1e-9)  # from E_d + E_c alone
            for _ in range(p.sa_iterations):
                if time.perf_counter() >= sa_deadline:
                    break
                cand = _sa_neighbour(flags, rng)
                steps += 1
                if cand is None:
                    continue
                if not cand.any() or cand.all():
                    continue  # both kinds exist: keep at least one robot per mode
                e_c, o_c = ev.energy(cand)
                accept = e_c <= energy or (temp > 0 and rng.random() < math.exp(-(e_c - energy) / temp))
                if accept:
                    flags, energy = cand, e_c
                    if e_c < best_e:
                        best_flags, best_e, best_owner = cand, e_c, o_c
                temp *= p.sa_cooling
        if p.refine_batch and (problem.synchronous or p.refine_task_flow):
            # after the SA: once per round (in every SA step it cost 5x the round's time)
            # the TSPs keep the rest of the budget
            best_owner = ev.refine(best_owner, best_flags, deadline=t0 + 0.8 * p.time_budget_s)
            best_e = ev.score(best_owner, best_flags)
        # TSP per cluster (open path from the robot's end point), then the travel-energy cutoff
        tsp_deadline = t0 + p.time_budget_s
        cut = 0
        for rb in range(r):
            members = np.flatnonzero(best_owner == rb)
            if members.size == 0:
                continue
            nodes = np.concatenate([[rb], r + ev.task_idx[members]])
            sub = cost[np.ix_(nodes, nodes)]
            left = max(tsp_deadline - time.perf_counter(), 0.0)
            res = solve_tsp(sub, start=0, closed=False,
                            params=TSPParams(time_limit_s=left, time_growth=0.0, kicks_per_node=p.tsp_kicks_per_node,
                                             stall_kicks_per_node=p.tsp_stall_kicks_per_node),
                            rng=rng)  # flat budget: ``left`` is what remains of the round's
            path = [int(nodes[i]) for i in res.order]
            kept = cut_long_legs(cost, path, p.max_leg_m, p.cutoff_from_index)
            cut += len(path) - 1 - kept
            tours[robots[rb].id] = [v - r for v in path[1 : 1 + kept]]
        self.last_stats = {
            "energy": best_e, "sa_steps": steps, "explorers": int(best_flags.sum()), "cut": cut,
            "dropped_unreachable": int(n_tasks - keep.sum() + (best_owner < 0).sum()),
            "time_s": time.perf_counter() - t0,
        }
        return Assignment(tours)
