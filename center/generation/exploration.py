"""Exploration task generation with viewpoint selection (paper section 4.1).

Steps, mirroring the paper:

1. Frontier cells (free cells bordering unknown, see :mod:`frontiers`), minus short
   segments and minus ``blocked`` regions the center gave up on, are reduced by
   farthest-point sampling to uniformly spread frontier points.
2. Candidate viewpoints are traversable planning cells reachable from at least one
   robot that lie within [min_view_dist, max_view_dist] of a frontier point and see
   it: a visibility sweep casts rays from each frontier point through the fine
   occupancy grid; occupied cells block, unknown cells block except within
   ``unknown_los_grace_m`` of the frontier point (a frontier borders unknown space).
   Line of sight is symmetric, so sweeping from the few frontier points is much
   cheaper than ray casting from every candidate.
3. Validity score.  The paper writes ``s = d_r - d_f`` and then selects the viewpoint
   with the *highest* score, while stating the intent "close to the nearest robot (to
   minimise moving effort) and far from obstacles (for safety)".  Maximising
   ``d_r - d_f`` would pick far-away viewpoints hugging walls, the opposite of that
   intent, so we maximise the negation: ``s = w_f * min(d_f, d_f_cap) - w_r * d_r``
   (equivalently, the paper's formula minimised).  ``d_r`` is the *travel* distance on
   the planning graph from the nearest robot (what the robot will actually drive;
   Euclidean distance would favour viewpoints behind walls), ``d_f`` the Euclidean
   distance from the cell to the nearest unfree (occupied or unknown) planning cell,
   capped because beyond ~1 m more clearance is no safer.
4. Greedy covering.  Repeatedly take the best remaining candidate, orient it so its
   field of view (``fov_deg``, the explorer-mode head camera) covers the most visible
   uncovered frontier points (centred on their angular span) and mark those covered.
   The paper then "sets the score of any candidate associated with the covered
   frontiers to zero"; since our scores can be negative we *remove* candidates
   instead.  With ``strict_suppression`` every candidate seeing a covered point is
   removed (literal); by default only candidates left with no uncovered visible point
   are removed and later selections count only uncovered points (see
   :class:`ExplorationParams`).  Either way each frontier point is covered at most
   once.  Stop at ``max_tasks`` or when no frontier point / candidate is left.

   Beyond the paper, "best" adds a view gain (``w_gain``, on by default): the paper's score
   alone ignores how much a view will reveal, so the nearest candidate wins, and that one
   sits at ``max_view_dist_m`` from a single frontier point. It sees 1.5 m past it (5 m
   camera), and the robot creeps along unknown space in steps of a metre, one head sweep
   each. The gain sums, over the uncovered frontier points a candidate would cover at its
   best heading, how deep past each the camera reaches, ``(gain_range_m - d) / gain_range_m``,
   and ``w_gain`` prices it in metres of travel. Over seeds 0-4 of the three size classes
   (4 robots, full-size cameras) it cut Ours' mission time by 27 / 17 / 29 % (small / medium /
   large) for about one O-Comp point (BENCHMARKS.md, session 11).

No reachable, unblocked frontier -> no tasks: that is how an exploration mission ends.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from center.generation.exploration_params import ExplorationParams
from center.generation.frontiers import extract_frontier_cells, farthest_point_sampling, points_outside_discs
from center.mapping.occupancy import OCCUPIED, UNKNOWN, OccupancyGrid
from center.planning.grid_paths import PlanningGrid

__all__ = [
    "ExplorationTask",
    "ExplorationResult",
    "frontier_visibility",
    "generate_exploration_tasks",
    "heading_slack",
]

_CHUNK = 16


@dataclass(frozen=True, eq=False)
class ExplorationTask:
    """Viewpoint (x, y, theta) in world metres/radians; ``covered`` (k, 2) frontier points
    it is meant to observe and ``covered_index`` their rows in ``frontier_points``. ``score`` is the
    validity score, ``gain`` the view gain it was chosen with (``ExplorationParams.w_gain``; 0 when
    gain is not weighed): the greedy selection took the largest ``score + w_gain * gain``."""

    x: float
    y: float
    theta: float
    score: float
    covered: np.ndarray
    covered_index: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    gain: float = 0.0


@dataclass(frozen=True, eq=False)
class ExplorationResult:
    """Tasks plus the intermediate sets (for visualisation and diagnostics).

    ``scores`` are the initial validity scores of ``candidates`` (before greedy removal);
    ``frontier_covered`` flags which ``frontier_points`` some task covers.
    """

    tasks: list[ExplorationTask]
    frontier_points: np.ndarray
    candidates: np.ndarray
    scores: np.ndarray
    frontier_covered: np.ndarray


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def frontier_visibility(
    grid: OccupancyGrid,
    frontier_xy: np.ndarray,
    max_dist: float,
    unknown_grace: float,
    angular_res_deg: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Visible range around each frontier point: (F, A) metres, plus the (A,) sweep angles.

    A point at distance d and bearing (from the frontier) nearest to sweep angle j is
    visible iff ``d < vis[f, j]``.  Rays are sampled every half fine cell; cells
    outside the known window count as unknown.  Frontier points are fine-cell centres,
    so the sampled cell offsets of the ray fan are the same for every frontier point:
    they are computed once and each frontier costs one integer gather.
    """
    f = np.asarray(frontier_xy, dtype=np.float64).reshape(-1, 2)
    n_ang = max(4, int(round(360.0 / angular_res_deg)))
    angles = -np.pi + np.arange(n_ang) * (2.0 * np.pi / n_ang)
    res = grid.resolution
    step = res / 2.0
    radii = np.arange(0.0, max_dist + step, step)
    vis = np.full((f.shape[0], n_ang), max_dist + step)
    bbox = grid.known_bbox()
    if bbox is None or f.shape[0] == 0:
        return vis, angles
    st = grid.state(bbox)
    # codes: 0 clear, 1 unknown, 2 occupied; padded with unknown so no bounds checks
    m = int(np.ceil(max_dist / res)) + 2
    code = np.pad(np.where(st == OCCUPIED, 2, np.where(st == UNKNOWN, 1, 0)).astype(np.uint8), m, constant_values=1)
    wp = code.shape[1]
    flat_code = code.ravel()
    # cell offsets of the ray fan from a cell centre
    ox = np.floor(0.5 + np.cos(angles)[:, None] * radii[None, :] / res).astype(np.int64)
    oy = np.floor(0.5 + np.sin(angles)[:, None] * radii[None, :] / res).astype(np.int64)
    offs = oy * wp + ox  # (A, K)
    thr = np.where(radii > unknown_grace, 1, 2).astype(np.uint8)  # unknown blocks beyond grace
    fiy, fix = grid.world_to_cell(f)
    base = (fiy - bbox[0] + m) * wp + (fix - bbox[2] + m)
    for c0 in range(0, f.shape[0], _CHUNK):  # chunks of frontier points bound memory
        idx = base[c0 : c0 + _CHUNK, None, None] + offs[None]
        blocked = flat_code[idx] >= thr
        first = np.argmax(blocked, axis=2)
        any_b = blocked.any(axis=2)
        vis[c0 : c0 + _CHUNK] = np.where(any_b, radii[first], max_dist + step)
    return vis, angles


def _visible_matrix(
    cand_xy: np.ndarray,
    frontier_xy: np.ndarray,
    vis: np.ndarray,
    angles: np.ndarray,
    params: ExplorationParams,
) -> np.ndarray:
    """(N, F) bool: candidate n is within view range of frontier f and sees it.

    Only pairs within ``max_view_dist_m`` are evaluated (KD-tree pair query).
    """
    out = np.zeros((cand_xy.shape[0], frontier_xy.shape[0]), dtype=bool)
    if cand_xy.shape[0] == 0 or frontier_xy.shape[0] == 0:
        return out
    pairs = cKDTree(cand_xy).sparse_distance_matrix(
        cKDTree(frontier_xy), params.max_view_dist_m, output_type="ndarray"
    )
    ci, fi, d = pairs["i"], pairs["j"], pairs["v"]
    n_ang = angles.size
    dx = cand_xy[ci, 0] - frontier_xy[fi, 0]
    dy = cand_xy[ci, 1] - frontier_xy[fi, 1]
    j = np.rint((np.arctan2(dy, dx) + np.pi) / (2.0 * np.pi / n_ang)).astype(np.int64) % n_ang
    ok = (d >= params.min_view_dist_m) & (d < vis[fi, j])
    out[ci[ok], fi[ok]] = True
    return out


def _orient(view_xy: np.ndarray, pts: np.ndarray, half_fov: float) -> tuple[float, np.ndarray]:
    """Heading covering the most points within +-half_fov, centred on their span."""
    phi = np.arctan2(pts[:, 1] - view_xy[1], pts[:, 0] - view_xy[0])
    diff = _wrap(phi[None, :] - phi[:, None])  # diff[j, i] = phi_i relative to phi_j
    inside = np.abs(diff) <= half_fov + 1e-9
    j = int(np.argmax(inside.sum(axis=1)))
    rel = diff[j, inside[j]]
    theta = float(_wrap(phi[j] + 0.5 * (rel.min() + rel.max())))
    return theta, inside[j]


def heading_slack(view_xy: np.ndarray, theta: float, pts: np.ndarray, half_fov: float) -> float:
    """How far (radians, either way) a view's heading may turn off ``theta`` with every point of ``pts``
    still within +-``half_fov``: :func:`_orient` centres the heading on the points' span, so a narrow span
    leaves room, and a robot arriving from one side need not turn all the way (``Task.theta_tolerance``).
    0 when the points fill the field of view or there are none."""
    pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    if not len(pts):
        return 0.0
    phi = np.arctan2(pts[:, 1] - view_xy[1], pts[:, 0] - view_xy[0])
    return float(max(0.0, half_fov - float(np.abs(_wrap(phi - theta)).max())))


_GAIN_BINS = 72


def _window_max(hist: np.ndarray, width: int) -> np.ndarray:
    """(M,) largest sum of ``width`` circularly consecutive bins of each row of ``hist`` (M, B)."""
    ext = np.concatenate([hist, hist[:, : width - 1]], axis=1)
    csum = np.concatenate([np.zeros((hist.shape[0], 1)), np.cumsum(ext, axis=1)], axis=1)
    return (csum[:, width:] - csum[:, :-width]).max(axis=1)


@dataclass(frozen=True)
class _ViewGains:
    """Best-heading view gains: the (candidate, frontier point) pairs in view with their depth weights
    ``(gain_range - d) / gain_range`` (clipped at 0) and bearing bins (5 degrees), built once per round.

    A candidate's gain over the uncovered points it sees is its weights summed over a circular window of
    the field of view at its best position: one vectorised pass, no per-candidate heading search.
    """

    n: int
    ci: np.ndarray
    fi: np.ndarray
    bins: np.ndarray
    w: np.ndarray
    width: int

    @classmethod
    def build(cls, cand_xy: np.ndarray, frontier_xy: np.ndarray, visible: np.ndarray, fov: float,
              gain_range: float) -> _ViewGains:
        ci, fi = np.nonzero(visible)  # row order: each candidate's pairs are contiguous
        dx = frontier_xy[fi, 0] - cand_xy[ci, 0]
        dy = frontier_xy[fi, 1] - cand_xy[ci, 1]
        w = np.clip((gain_range - np.hypot(dx, dy)) / gain_range, 0.0, 1.0)
        b = ((np.arctan2(dy, dx) + np.pi) / (2.0 * np.pi) * _GAIN_BINS).astype(np.int64) % _GAIN_BINS
        width = max(1, min(_GAIN_BINS, int(round(fov / (2.0 * np.pi) * _GAIN_BINS))))
        return cls(cand_xy.shape[0], ci, fi, b, w, width)

    def gains(self, uncovered: np.ndarray) -> np.ndarray:
        """(N,) every candidate's gain over the ``uncovered`` frontier points it sees."""
        hist = np.bincount(self.ci * _GAIN_BINS + self.bins, weights=self.w * uncovered[self.fi],
                           minlength=self.n * _GAIN_BINS)
        return _window_max(hist.reshape(self.n, _GAIN_BINS), self.width)

    def gain_of(self, c: int, uncovered: np.ndarray) -> float:
        """Candidate ``c``'s gain, summed as :meth:`gains` sums it (the same float result)."""
        lo, hi = np.searchsorted(self.ci, [c, c + 1])
        keep = uncovered[self.fi[lo:hi]]
        hist = np.bincount(self.bins[lo:hi][keep], weights=self.w[lo:hi][keep], minlength=_GAIN_BINS)
        return float(_window_max(hist[None, :], self.width)[0])


def generate_exploration_tasks(
    grid: OccupancyGrid,
    planning: PlanningGrid | None,
    robot_xy: np.ndarray,
    params: ExplorationParams | None = None,
    blocked: np.ndarray | list[tuple[float, float, float]] | None = None,
    keep: Callable[[np.ndarray], np.ndarray] | None = None,
    targets: np.ndarray | None = None,
) -> ExplorationResult:
    """Exploration viewpoints for this round (see module docstring).

    Args:
        grid: fused occupancy grid.
        planning: planning grid built from ``grid`` (built here from
            ``params.robot_radius_m`` / ``coarse_resolution_m`` when None).
        robot_xy: (R, 2) current robot positions (world metres).
        params: generation parameters.
        blocked: (x, y, radius) discs whose frontier cells are ignored (frontiers the
            center gave up on), so missions terminate when the rest is unreachable.
        keep: (N, 2) frontier cells -> (N,) bool, False for cells to ignore (a mission on one region of a
            pre-split scene). Filtering the cells rather than the tasks matters: the ``max_tasks`` best
            viewpoints of the whole map may all look outside the region while frontier inside it remains.
        targets: (M, 2) free cells to observe instead of the frontier (the planner's cells beside obstacles
            no camera saw, once the frontier yields no task: ``ExplorationPlanner.plan``), sampled and covered alike.
    """
    p = params if params is not None else ExplorationParams()
    if planning is None:
        planning = PlanningGrid.from_occupancy(
            grid, robot_radius=p.robot_radius_m, coarse_resolution=p.coarse_resolution_m
        )
    robots = np.asarray(robot_xy, dtype=np.float64).reshape(-1, 2)
    blocked_arr = None if blocked is None or len(blocked) == 0 else np.asarray(blocked, dtype=np.float64).reshape(-1, 3)
    empty2 = np.empty((0, 2))

    if targets is None:
        cells = extract_frontier_cells(grid, p.frontier_min_length_m, blocked_arr, p.frontier_min_unknown_m2)
    else:
        cells = np.asarray(targets, dtype=np.float64).reshape(-1, 2)
        cells = cells[points_outside_discs(cells, blocked_arr)]
    if keep is not None and cells.shape[0]:
        cells = cells[np.asarray(keep(cells), dtype=bool)]
    start = robots.mean(axis=0) if robots.shape[0] else None
    fidx = farthest_point_sampling(cells, p.frontier_spacing_m, start, p.max_frontier_points)
    frontier_xy = cells[fidx] if cells.shape[0] else empty2
    nf = frontier_xy.shape[0]
    if nf == 0 or robots.shape[0] == 0 or planning.n_nodes == 0:
        return ExplorationResult([], frontier_xy, empty2, np.empty(0), np.zeros(nf, dtype=bool))

    d_r_field = planning.distance_field(robots)
    node_xy = planning.node_xy()
    d_r = d_r_field[planning.node_cells[:, 0], planning.node_cells[:, 1]]
    reach = np.isfinite(d_r)
    # only cells that can be within view range of some frontier point
    lo = frontier_xy.min(axis=0) - p.max_view_dist_m
    hi = frontier_xy.max(axis=0) + p.max_view_dist_m
    near = reach & np.all((node_xy >= lo) & (node_xy <= hi), axis=1)
    pool = np.flatnonzero(near)
    vis, angles = frontier_visibility(
        grid, frontier_xy, p.max_view_dist_m, p.unknown_los_grace_m, p.los_angular_res_deg
    )
    visible = _visible_matrix(node_xy[pool], frontier_xy, vis, angles, p)
    is_cand = visible.any(axis=1)
    cand_nodes = pool[is_cand]
    visible = visible[is_cand]
    cand_xy = node_xy[cand_nodes]
    cells_c = planning.node_cells[cand_nodes]
    d_f = planning.unfree_distance[cells_c[:, 0], cells_c[:, 1]]
    scores = p.w_f * np.minimum(d_f, p.d_f_cap_m) - p.w_r * d_r[cand_nodes]

    covered = np.zeros(nf, dtype=bool)
    active = np.ones(cand_xy.shape[0], dtype=bool)
    half_fov = np.deg2rad(p.fov_deg) / 2.0
    tasks: list[ExplorationTask] = []
    # Lazy greedy: a view's gain only shrinks as others cover its points, so a value computed earlier bounds it
    # from above. Take the best bound; if it is stale, recompute that one candidate and look again. The pick is
    # the eager one, ties included (the lowest index among the largest values), at a few candidates a round.
    gains = np.zeros(cand_xy.shape[0])
    value = scores
    fresh = np.ones(cand_xy.shape[0], dtype=bool)
    view_gains = None
    if p.w_gain > 0:
        view_gains = _ViewGains.build(cand_xy, frontier_xy, visible, 2.0 * half_fov, p.gain_range_m)
        gains = view_gains.gains(np.ones(nf, dtype=bool))
        value = scores + p.w_gain * gains
    while len(tasks) < p.max_tasks and active.any() and not covered.all():  # <= max_tasks rounds
        while True:
            c = int(np.argmax(np.where(active, value, -np.inf)))
            if view_gains is None or fresh[c]:
                break
            gains[c] = view_gains.gain_of(c, ~covered)
            value[c] = scores[c] + p.w_gain * gains[c]
            fresh[c] = True
        seen = np.flatnonzero(visible[c] & ~covered)
        if seen.size == 0:
            active[c] = False
            continue
        theta, in_fov = _orient(cand_xy[c], frontier_xy[seen], half_fov)
        cov = seen[in_fov]
        covered[cov] = True
        fresh[:] = False
        if p.strict_suppression:
            active &= ~visible[:, cov].any(axis=1)
        else:
            active &= (visible & ~covered[None, :]).any(axis=1)
        active[c] = False
        pts = frontier_xy[cov].copy()
        pts.setflags(write=False)
        cov.setflags(write=False)
        tasks.append(
            ExplorationTask(float(cand_xy[c, 0]), float(cand_xy[c, 1]), theta, float(scores[c]), pts, cov,
                            float(gains[c]))
        )
    return ExplorationResult(tasks, frontier_xy, cand_xy, scores, covered)
