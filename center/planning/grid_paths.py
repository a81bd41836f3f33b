"""Travel costs and collision-free routes on the occupancy grid for a disc robot.

Used in every planning round (task costs for assignment, exploration scoring,
routes sent to robots), so construction and queries are vectorised and the
expensive part -- Dijkstra -- is a single multi-source ``scipy.sparse.csgraph``
call per query.

Pipeline of :meth:`PlanningGrid.from_occupancy`:

1. Crop the fine occupancy state to the known bounding box (+ padding), aligned to
   multiples of the coarsening factor so coarse cells are stable between rounds.
2. Coarsen by ``k = coarse_resolution / fine_resolution``: a coarse cell is
   OCCUPIED if any fine cell is occupied (thin walls must survive coarsening),
   FREE if none is occupied and at least ``free_fraction`` (default half) of its
   fine cells are free (isolated unobserved speckles must not fragment free space),
   UNKNOWN otherwise.
3. Obstacles = occupied (+ unknown unless ``unknown_is_free``); the crop border
   counts as obstacle.  A cell is traversable iff its clearance (Euclidean distance
   transform from its centre to the nearest obstacle cell centre, minus half a
   cell, i.e. approximately to the obstacle's boundary) is >= ``robot_radius``.
4. 8-connected graph over traversable cells, edge weight = metric length
   (diagonal = sqrt(2)*res); diagonal moves require both orthogonal neighbours
   traversable (no corner cutting), except on a grid built with ``cut_corners``, where
   a corner-cutting step costs ``CORNER_CUT_COST`` times its length.

Distances are 8-connected grid path lengths (octile metric: up to ~8 % longer than
the any-angle length); :meth:`PlanningGrid.route` shortcuts paths, so route lengths
are close to the true any-angle length.

Cost matrices for task assignment (:meth:`PlanningGrid.cost_matrix`): one Dijkstra per unique
snapped node costs ~0.5 us per graph node (30 ms per source on a 30 m x 20 m map at 0.1 m), so a
round with hundreds of tasks cannot afford the planning grid itself. Small rounds (few unique nodes)
stay exact; larger ones run on a graph coarsened by an integer factor k (a coarse cell is traversable
if any of its k x k fine cells is -- the inflation band around a wall is >= 2 * robot_radius + one
cell wide, so for k * res <= that band walls survive), with k picked so that sources x coarse nodes
stays within a work budget. ``limit`` caps how far a Dijkstra searches: pairs farther apart become
inf ("too far for this round"), which the assigners treat as unreachable.

Query points are snapped to the nearest traversable cell within ``max_snap_m``, out of pockets of
fewer than ``POCKET_NODES`` cells (robots' own cells often look unknown/occupied/inflated); distances add the
Euclidean offsets from the query points to their snapped cell centres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from center.mapping.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from center.mapping.raycast2d import cell_to_xy, sample_segments, xy_to_cell

__all__ = ["PlanningGrid", "densify_trail"]

_SQRT2 = float(np.sqrt(2.0))


TRAIL_JOIN_M = 0.7
"""Consecutive trail positions at most this far apart are joined (a robot reports about once a second at
0.6 m/s); a longer gap is a jump (another robot's rows, a restart) or a turn, and is not drawn."""


def densify_trail(points: np.ndarray, spacing: float) -> np.ndarray:
    """The finite positions of a trail (N, 2; a row of NaN separates two robots' trails) plus points every
    ``spacing`` along each step of at most ``TRAIL_JOIN_M`` between consecutive positions."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    parts = [points[np.all(np.isfinite(points), axis=1)]]
    if len(points) > 1:
        a, b = points[:-1], points[1:]
        with np.errstate(invalid="ignore"):
            step = np.linalg.norm(b - a, axis=1)
            join = (step <= TRAIL_JOIN_M) & (step > spacing)
        if join.any():
            n = np.ceil(step[join] / spacing).astype(np.int64)
            seg = np.repeat(np.flatnonzero(join), n)
            frac = (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n) + 0.5) / np.repeat(n, n)
            parts.append(a[seg] + (b[seg] - a[seg]) * frac[:, None])
    return np.vstack(parts)


def _cells_under(points: np.ndarray, ox: float, oy: float, res: float,
                 shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Cells (iy, ix) of a grid at ``res`` (origin ox, oy) holding the (N, 2) points that fall inside it."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    ix = np.floor((pts[:, 0] - ox) / res).astype(np.int64)
    iy = np.floor((pts[:, 1] - oy) / res).astype(np.int64)
    ok = (iy >= 0) & (iy < shape[0]) & (ix >= 0) & (ix < shape[1])
    return iy[ok], ix[ok]


def _build_graph(traversable: np.ndarray, res: float, cut_corners: bool = False
                 ) -> tuple[np.ndarray, np.ndarray, csr_matrix]:
    """Vectorised 8-connected CSR graph over traversable cells (both edge directions).

    A diagonal step needs both of its corner cells traversable (no corner cut); with ``cut_corners`` one
    without them is an edge too, at ``CORNER_CUT_COST`` times its length.
    """
    h, w = traversable.shape
    node_id = np.full((h, w), -1, dtype=np.int64)
    cells = np.argwhere(traversable)
    node_id[cells[:, 0], cells[:, 1]] = np.arange(cells.shape[0])
    t = traversable
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    wts: list[np.ndarray] = []

    def add(edge: np.ndarray, a: np.ndarray, b: np.ndarray, length: float) -> None:
        rows.append(a[edge])
        cols.append(b[edge])
        wts.append(np.full(rows[-1].size, length))

    add(t[:, :-1] & t[:, 1:], node_id[:, :-1], node_id[:, 1:], res)  # right
    add(t[:-1, :] & t[1:, :], node_id[:-1, :], node_id[1:, :], res)  # up
    ends_ur, ends_ul = t[:-1, :-1] & t[1:, 1:], t[:-1, 1:] & t[1:, :-1]
    both_ur, both_ul = t[1:, :-1] & t[:-1, 1:], t[1:, 1:] & t[:-1, :-1]  # each diagonal's corner cells
    add(ends_ur & both_ur, node_id[:-1, :-1], node_id[1:, 1:], res * _SQRT2)  # up-right
    add(ends_ul & both_ul, node_id[:-1, 1:], node_id[1:, :-1], res * _SQRT2)  # up-left
    if cut_corners:
        add(ends_ur & ~both_ur, node_id[:-1, :-1], node_id[1:, 1:], res * _SQRT2 * CORNER_CUT_COST)
        add(ends_ul & ~both_ul, node_id[:-1, 1:], node_id[1:, :-1], res * _SQRT2 * CORNER_CUT_COST)
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    wt = np.concatenate(wts)
    n = cells.shape[0]
    graph = csr_matrix((np.concatenate([wt, wt]), (np.concatenate([r, c]), np.concatenate([c, r]))), shape=(n, n))
    return node_id, cells, graph


CORNER_CUT_COST = 10.0
"""A diagonal step that cuts a corner (``PlanningGrid.from_occupancy``'s ``cut_corners``) counts as this many
times its length: a route takes one only where going round is much longer, or impossible."""


POCKET_NODES = 10
"""A connected set of traversable cells smaller than this (0.1 m^2 at 0.1 m) is a pocket: a cell or two the
trail made traversable inside an inflated corner, joined to the rest only diagonally (no corner cut). Points
snap out of pockets: a robot standing in one had no route anywhere and idled for the rest of a mission."""


def _snappable(traversable: np.ndarray, cells: np.ndarray, graph: csr_matrix) -> np.ndarray:
    """Traversable cells outside pockets (all of them when every component is a pocket)."""
    _, labels = connected_components(graph, directed=False)
    size = np.bincount(labels)
    keep = size[labels] >= POCKET_NODES
    if not keep.any():
        return traversable
    out = np.zeros_like(traversable)
    out[cells[keep, 0], cells[keep, 1]] = True
    return out


def _chain(pred: np.ndarray, start: int, root: int) -> np.ndarray | None:
    """Nodes from ``start`` back to ``root`` following predecessors, via pointer doubling.

    Avoids a Python loop over path cells: log2(N) vectorised gathers build jump
    tables, the path length is found by binary lifting and all path nodes are
    then gathered at once.
    """
    n = pred.size
    p = pred.copy()
    p[p < 0] = np.arange(n)[p < 0]  # roots and unreached nodes point to themselves
    p[root] = root
    levels = max(1, int(np.ceil(np.log2(max(n, 2)))) + 1)
    jumps = [p]
    for _ in range(levels - 1):
        jumps.append(jumps[-1][jumps[-1]])
    if jumps[-1][start] != root:
        return None
    # binary lifting: largest number of steps that has not yet reached root
    steps = 0
    node = start
    for k in range(levels - 1, -1, -1):
        nxt = jumps[k][node]
        if nxt != root:
            node = nxt
            steps += 1 << k
    length = steps + 1 if start != root else 0  # number of edges
    idx = np.arange(length + 1)
    out = np.full(length + 1, start, dtype=np.int64)
    for k in range(levels):
        bit = ((idx >> k) & 1).astype(bool)
        out[bit] = jumps[k][out[bit]]
    return out


@dataclass(frozen=True, eq=False)
class PlanningGrid:
    """Inflated coarse grid + 8-connected travel graph.  Build with :meth:`from_occupancy`.

    Attributes:
        origin_x, origin_y: world position of the lower-left corner of coarse cell (0, 0).
        resolution: coarse cell size (m).  Cell (iy, ix) covers x in
            [origin_x + ix*res, origin_x + (ix+1)*res), likewise y.
        robot_radius: inflation radius (m).
        coarse_state: int8 UNKNOWN/FREE/OCCUPIED per coarse cell.
        traversable: bool, robot centre may be at this cell.
        cut_corners: diagonal steps may cut corners (see :meth:`from_occupancy`).
        clearance: metres from cell centre to the nearest obstacle boundary (obstacle
            as defined by ``unknown_is_free``).
        unfree_distance: same but obstacles = occupied or unknown (the paper's d_f).
        node_id: (H, W) graph node of each cell, -1 if not traversable.
        node_cells: (N, 2) (iy, ix) of each node.
        graph: (N, N) csr_matrix of edge lengths in metres.
        max_snap_m: maximum distance from a query point to its snapped cell.
    """

    origin_x: float
    origin_y: float
    resolution: float
    robot_radius: float
    coarse_state: np.ndarray
    traversable: np.ndarray
    clearance: np.ndarray
    unfree_distance: np.ndarray
    node_id: np.ndarray
    node_cells: np.ndarray
    graph: csr_matrix
    max_snap_m: float
    cut_corners: bool
    _snap_iy: np.ndarray
    _snap_ix: np.ndarray
    _coarse_cache: dict[int, tuple[np.ndarray, csr_matrix]] = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------------ build
    @classmethod
    def from_occupancy(
        cls,
        grid: OccupancyGrid,
        robot_radius: float = 0.3,
        coarse_resolution: float = 0.1,
        unknown_is_free: bool = False,
        free_fraction: float = 0.5,
        pad_m: float = 1.0,
        max_snap_m: float = 1.0,
        clear_discs: np.ndarray | None = None,
        trail: np.ndarray | None = None,
        cut_corners: bool = False,
    ) -> PlanningGrid:
        """Build from an occupancy grid (see module docstring for the rules).

        ``clear_discs`` rows (x, y, radius): coarse cells whose centre lies inside are
        forced FREE before inflation -- pass the robots' current footprints, whose floor
        is traversable by definition but often unobserved (otherwise the inflated blob
        of unknown around a robot makes it snap to one arbitrary side of it).

        ``trail`` (N, 2): points robot centres passed (a robot's reported positions densified with
        :func:`densify_trail`, or cell centres of them); the cells holding them are traversable whatever
        the map says. Why: a robot centre that stood there had nothing within its radius, but the fused map
        can narrow a passage a robot drove through (depth noise, close-up scans of the furniture beside
        it) until inflation closes it; two robots once sat 9 minutes in a pocket of a large scene that the
        planner no longer connected to anything.

        ``cut_corners``: a diagonal step between two traversable cells is an edge even when its corner cells
        are not traversable (at ``CORNER_CUT_COST`` times its length). Why: every point of a step lies within
        half its length of one of its ends, and clearance changes no faster than distance, so a robot centre
        on a diagonal step keeps at least its radius less 0.07 m (at 0.1 m cells) to anything mapped, against
        0.05 m on a straight step; the corner rule buys 2 cm and closes bent corridors a robot fits through:
        a 45 degree corridor narrower than 0.78 m, and on large seed 7 a 0.8 m gap between a bed and a shelf
        that hid a third of the apartment (``MissionParams.relaxed_corner_cut``).
        """
        if robot_radius < 0:
            raise ValueError(f"robot_radius must be >= 0, got {robot_radius}")
        k_float = coarse_resolution / grid.resolution
        k = int(round(k_float))
        if k < 1 or abs(k - k_float) > 1e-6:
            raise ValueError(
                f"coarse_resolution ({coarse_resolution}) must be an integer multiple of the "
                f"occupancy resolution ({grid.resolution})"
            )
        if not 0 < free_fraction <= 1:
            raise ValueError(f"free_fraction must be in (0, 1], got {free_fraction}")
        if pad_m < 0 or max_snap_m < 0:
            raise ValueError("pad_m and max_snap_m must be >= 0")
        h, w = grid.shape
        bbox = grid.known_bbox()
        if bbox is None:
            bbox = (h // 2, h // 2 + 1, w // 2, w // 2 + 1)
        pad = int(np.ceil(pad_m / grid.resolution)) + k
        y0 = max(0, (bbox[0] - pad) // k * k)
        x0 = max(0, (bbox[2] - pad) // k * k)
        y1 = min(h, -(-(bbox[1] + pad) // k) * k)
        x1 = min(w, -(-(bbox[3] + pad) // k) * k)
        fine = grid.state((y0, y1, x0, x1))
        hc, wc = -(-fine.shape[0] // k), -(-fine.shape[1] // k)
        padded = np.full((hc * k, wc * k), UNKNOWN, dtype=np.int8)
        padded[: fine.shape[0], : fine.shape[1]] = fine
        blocks = padded.reshape(hc, k, wc, k)
        n_occ = np.count_nonzero(blocks == OCCUPIED, axis=(1, 3))
        n_free = np.count_nonzero(blocks == FREE, axis=(1, 3))
        coarse = np.full((hc, wc), UNKNOWN, dtype=np.int8)
        coarse[(n_occ == 0) & (n_free >= free_fraction * k * k)] = FREE
        coarse[n_occ > 0] = OCCUPIED
        res = coarse_resolution
        if clear_discs is not None and len(clear_discs):
            cd = np.asarray(clear_discs, dtype=np.float64).reshape(-1, 3)
            ox = grid.origin_x + x0 * grid.resolution
            oy = grid.origin_y + y0 * grid.resolution
            cx = ox + (np.arange(wc) + 0.5) * res
            cy = oy + (np.arange(hc) + 0.5) * res
            inside = np.zeros((hc, wc), dtype=bool)
            for dx, dy, dr in cd:  # a handful of robots
                inside |= (cx[None, :] - dx) ** 2 + (cy[:, None] - dy) ** 2 <= dr * dr
            coarse[inside] = FREE

        def clearance_of(obstacle: np.ndarray) -> np.ndarray:
            # pad with a ring of obstacle: the crop border bounds the world
            ob = np.pad(obstacle, 1, constant_values=True)
            d = ndimage.distance_transform_edt(~ob, sampling=res)[1:-1, 1:-1]
            return np.maximum(d - res / 2.0, 0.0)

        unfree = coarse != FREE
        obstacle = (coarse == OCCUPIED) if unknown_is_free else unfree
        unfree_distance = clearance_of(unfree)
        clearance = unfree_distance if not unknown_is_free else clearance_of(obstacle)
        traversable = ~obstacle & (clearance >= robot_radius - 1e-9)
        if trail is not None and len(trail):
            ox = grid.origin_x + x0 * grid.resolution
            oy = grid.origin_y + y0 * grid.resolution
            ty, tx = _cells_under(trail, ox, oy, res, (hc, wc))
            traversable[ty, tx] = True
        node_id, cells, graph = _build_graph(traversable, res, cut_corners)
        if cells.shape[0] > 0:
            snappable = _snappable(traversable, cells, graph)
            _, (siy, six) = ndimage.distance_transform_edt(~snappable, return_indices=True)
        else:
            siy = np.full(traversable.shape, -1, dtype=np.int64)
            six = siy.copy()
        return cls(
            origin_x=grid.origin_x + x0 * grid.resolution,
            origin_y=grid.origin_y + y0 * grid.resolution,
            resolution=res,
            robot_radius=float(robot_radius),
            coarse_state=coarse,
            traversable=traversable,
            clearance=clearance,
            unfree_distance=unfree_distance,
            node_id=node_id,
            node_cells=cells,
            graph=graph,
            max_snap_m=float(max_snap_m),
            cut_corners=bool(cut_corners),
            _snap_iy=np.asarray(siy, dtype=np.int64),
            _snap_ix=np.asarray(six, dtype=np.int64),
        )

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        return self.traversable.shape  # type: ignore[return-value]

    @property
    def n_nodes(self) -> int:
        return int(self.node_cells.shape[0])

    def world_to_cell(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(..., 2) world xy -> (iy, ix) int64 (unclipped)."""
        xy = np.asarray(xy, dtype=np.float64)
        return xy_to_cell(xy[..., 0], xy[..., 1], self.origin_x, self.origin_y, self.resolution)

    def cell_to_world(self, iy: np.ndarray, ix: np.ndarray) -> np.ndarray:
        """Cell indices -> (..., 2) world xy of cell centres."""
        return cell_to_xy(iy, ix, self.origin_x, self.origin_y, self.resolution)

    def node_xy(self, nodes: np.ndarray | None = None) -> np.ndarray:
        """World xy of graph nodes (all nodes when ``nodes`` is None)."""
        c = self.node_cells if nodes is None else self.node_cells[np.asarray(nodes)]
        return self.cell_to_world(c[..., 0], c[..., 1])

    def is_traversable(self, xy: np.ndarray) -> np.ndarray:
        """Bool per query point: its cell is inside the grid and traversable."""
        iy, ix = self.world_to_cell(xy)
        h, w = self.shape
        inb = (iy >= 0) & (iy < h) & (ix >= 0) & (ix < w)
        out = np.zeros(iy.shape, dtype=bool)
        out[inb] = self.traversable[iy[inb], ix[inb]]
        return out

    def snap(self, xy: np.ndarray) -> np.ndarray:
        """Node id of the nearest traversable cell for each (M, 2) point, -1 if none within max_snap_m.

        A (2,) input returns a 0-d array.
        """
        nodes, _ = self._snap_with_offset(xy)
        return nodes

    def _snap_with_offset(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xy = np.asarray(xy, dtype=np.float64)
        h, w = self.shape
        iy, ix = self.world_to_cell(xy)
        if self.n_nodes == 0:
            return np.full(iy.shape, -1, dtype=np.int64), np.full(iy.shape, np.inf)
        iy = np.clip(iy, 0, h - 1)
        ix = np.clip(ix, 0, w - 1)
        sy, sx = self._snap_iy[iy, ix], self._snap_ix[iy, ix]
        centre = self.cell_to_world(sy, sx)
        off = np.hypot(centre[..., 0] - xy[..., 0], centre[..., 1] - xy[..., 1])
        nodes = self.node_id[sy, sx]
        ok = off <= self.max_snap_m
        return np.where(ok, nodes, -1), np.where(ok, off, np.inf)

    # ------------------------------------------------------------------ queries
    def distance_field(self, sources_xy: np.ndarray) -> np.ndarray:
        """(H, W) travel distance (m) from the nearest source to each cell; inf if unreachable.

        One Dijkstra run (``min_only``); the sources' snap offsets are ignored (they are
        below ``max_snap_m`` and identical for all cells reached from the same source).
        """
        out = np.full(self.shape, np.inf)
        nodes = np.atleast_1d(self.snap(np.asarray(sources_xy, dtype=np.float64).reshape(-1, 2)))
        nodes = np.unique(nodes[nodes >= 0])
        if nodes.size == 0:
            return out
        d = dijkstra(self.graph, indices=nodes, min_only=True)
        out[self.node_cells[:, 0], self.node_cells[:, 1]] = d
        return out

    def distances(self, sources_xy: np.ndarray, targets_xy: np.ndarray) -> np.ndarray:
        """(S, T) travel distances in metres, np.inf where unreachable or unsnappable.

        One multi-source Dijkstra call from the smaller unique side (the graph is
        undirected, so D(S, T) = D(T, S)^T).
        """
        src = np.asarray(sources_xy, dtype=np.float64).reshape(-1, 2)
        tgt = np.asarray(targets_xy, dtype=np.float64).reshape(-1, 2)
        out = np.full((src.shape[0], tgt.shape[0]), np.inf)
        if src.shape[0] == 0 or tgt.shape[0] == 0:
            return out
        sn, so = self._snap_with_offset(src)
        tn, to = self._snap_with_offset(tgt)
        su = np.unique(sn[sn >= 0])
        tu = np.unique(tn[tn >= 0])
        if su.size == 0 or tu.size == 0:
            return out
        swap = tu.size < su.size
        runs = tu if swap else su
        d = dijkstra(self.graph, indices=runs)  # (U, N)
        if swap:
            d = d.T  # (N, U): rows = any node, cols = unique targets
            sv, tv = sn >= 0, tn >= 0
            sub = d[np.ix_(sn[sv], np.searchsorted(tu, tn[tv]))]
        else:
            sv, tv = sn >= 0, tn >= 0
            sub = d[np.ix_(np.searchsorted(su, sn[sv]), tn[tv])]
        out[np.ix_(np.flatnonzero(sv), np.flatnonzero(tv))] = sub + so[sv][:, None] + to[tv][None, :]
        return out

    def all_pairs(self, points_xy: np.ndarray) -> np.ndarray:
        """(P, P) travel distances between points (symmetric up to float rounding)."""
        d = self.distances(points_xy, points_xy)
        return np.minimum(d, d.T)

    def _coarse(self, k: int) -> tuple[np.ndarray, csr_matrix]:
        """(fine node -> coarse node, coarse graph) for factor k; built once per grid and factor."""
        hit = self._coarse_cache.get(k)
        if hit is not None:
            return hit
        h, w = self.shape
        hc, wc = -(-h // k), -(-w // k)
        def coarsen(mask: np.ndarray) -> np.ndarray:
            padded = np.zeros((hc * k, wc * k), dtype=bool)
            padded[:h, :w] = mask
            return padded.reshape(hc, k, wc, k).any(axis=(1, 3))

        node_id, _, graph = _build_graph(coarsen(self.traversable), self.resolution * k, self.cut_corners)
        fine_to_coarse = node_id[self.node_cells[:, 0] // k, self.node_cells[:, 1] // k]
        self._coarse_cache[k] = (fine_to_coarse, graph)
        return fine_to_coarse, graph

    def cost_matrix(
        self,
        points_xy: np.ndarray,
        *,
        max_nodes_exact: int = 4,
        exact_work: float = 2.5e5,
        coarse_factor: int | None = None,
        work_budget: float = 2.5e6,
        limit: float = np.inf,
    ) -> np.ndarray:
        """(P, P) symmetric travel costs (m) between points for assignment; inf = unreachable.

        Exact (as :meth:`all_pairs`, zero diagonal) when at most ``max_nodes_exact`` unique snapped
        nodes or unique nodes x graph nodes <= ``exact_work`` (~25-50 ms of scipy Dijkstra: a mission
        round of ~12 points on a 10-20k node map stays exact). Otherwise Dijkstra on the grid coarsened
        by ``coarse_factor`` (None: the smallest factor in 2..4 with unique coarse sources x coarse
        nodes <= ``work_budget``, ~1 s of Dijkstra). Coarse costs are coarse path length + both snap
        offsets, floored at the straight-line distance (a valid lower bound). Agreement with the exact
        costs on a multi-room map: median relative error ~1 / 1.6 / 2.4 % at k = 2 / 3 / 4, absolute
        error <= ~0.3 m at k <= 3 and ~0.8 m at k = 4 (tests: <= 6 % + k cells). ``limit`` (m):
        Dijkstra stops there and farther pairs are inf (default: unlimited).
        """
        pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
        p = pts.shape[0]
        if p == 0:
            return np.zeros((0, 0))
        fn, fo = self._snap_with_offset(pts)
        ok = fn >= 0
        n_unique = np.unique(fn[ok]).size
        n_fine = max(self.n_nodes, 1)
        if n_unique <= max_nodes_exact or (coarse_factor is None and n_unique * n_fine <= exact_work):
            return self._exact_pairs(fn, fo, limit)
        if coarse_factor is None:
            coarse_factor = 4
            for k in (2, 3):
                if n_unique * n_fine / (k * k) <= work_budget:
                    coarse_factor = k
                    break
        f2c, graph = self._coarse(int(coarse_factor))
        out = np.full((p, p), np.inf)
        cn = np.where(ok, f2c[np.maximum(fn, 0)], -1)
        ok &= cn >= 0
        cu, inv = np.unique(cn[ok], return_inverse=True)
        if cu.size:
            d = dijkstra(graph, indices=cu, limit=limit)[:, cu]  # (U, U)
            d = np.minimum(d, d.T)
            idx = np.flatnonzero(ok)
            sub = d[np.ix_(inv, inv)] + fo[idx][:, None] + fo[idx][None, :]
            euclid = np.hypot(pts[idx, None, 0] - pts[None, idx, 0], pts[idx, None, 1] - pts[None, idx, 1])
            sub = np.maximum(sub, euclid)
            sub[sub > limit] = np.inf
            out[np.ix_(idx, idx)] = sub
        out = np.minimum(out, out.T)  # exactly symmetric (offset sums round differently per side)
        np.fill_diagonal(out, 0.0)
        return out

    def _exact_pairs(self, fn: np.ndarray, fo: np.ndarray, limit: float) -> np.ndarray:
        """Exact fine-grid pair costs for snapped nodes ``fn`` (-1: unsnappable) and offsets ``fo``."""
        p = fn.size
        out = np.full((p, p), np.inf)
        ok = fn >= 0
        fu, inv = np.unique(fn[ok], return_inverse=True)
        if fu.size:
            d = dijkstra(self.graph, indices=fu, limit=limit)[:, fu]
            d = np.minimum(d, d.T)
            idx = np.flatnonzero(ok)
            sub = d[np.ix_(inv, inv)] + fo[idx][:, None] + fo[idx][None, :]
            sub[sub > limit] = np.inf
            out[np.ix_(idx, idx)] = sub
        out = np.minimum(out, out.T)  # exactly symmetric (offset sums round differently per side)
        np.fill_diagonal(out, 0.0)
        return out

    def segment_clear(
        self, p0: np.ndarray, p1: np.ndarray, free_near: np.ndarray | None = None
    ) -> np.ndarray:
        """Bool per segment: every sample lies in a traversable cell.

        ``free_near`` rows (x, y, r) exempt samples within r of (x, y) -- used to let a
        robot leave its own (possibly non-traversable) cell toward its snapped cell.
        """
        p0 = np.asarray(p0, dtype=np.float64).reshape(-1, 2)
        p1 = np.asarray(p1, dtype=np.float64).reshape(-1, 2)
        s = sample_segments(p0, p1, step=self.resolution / 2.0, include_end=True)
        ok = self.is_traversable(np.stack([s.x, s.y], axis=-1))
        if free_near is not None and len(free_near):
            fn = np.asarray(free_near, dtype=np.float64).reshape(-1, 3)
            dx = s.x[:, None] - fn[None, :, 0]
            dy = s.y[:, None] - fn[None, :, 1]
            ok |= np.any(dx * dx + dy * dy <= fn[None, :, 2] ** 2, axis=1)
        bad = np.zeros(p0.shape[0], dtype=bool)
        bad[s.seg[~ok]] = True
        return ~bad

    def route(self, a_xy: np.ndarray, b_xy: np.ndarray) -> np.ndarray | None:
        """(N, 2) waypoints from a to b (endpoints exact), or None if unreachable.

        Shortest 8-connected path via Dijkstra predecessors, then greedy line-of-sight
        shortcutting on the inflated grid: from each kept waypoint jump to the farthest
        later path point whose straight segment stays on traversable cells.
        """
        a = np.asarray(a_xy, dtype=np.float64).reshape(2)
        b = np.asarray(b_xy, dtype=np.float64).reshape(2)
        (na, nb), (oa, ob) = self._snap_with_offset(np.stack([a, b]))
        if na < 0 or nb < 0:
            return None
        if na == nb:
            return np.stack([a, b])
        # A bounded search first: most legs are short, and a Dijkstra limited to 2x the straight line
        # (+ slack for detours) visits a fraction of the map. Nodes within the limit get exact
        # distances and predecessors, so when ``na`` is reached the path is the true shortest one.
        ca, cb = self.node_xy(np.array([na, nb]))
        euclid = float(np.hypot(*(ca - cb)))
        nodes = None
        for limit in (2.0 * euclid + 3.0, np.inf):
            _, pred = dijkstra(self.graph, indices=int(nb), return_predecessors=True, limit=limit)
            if pred[na] >= 0:
                nodes = _chain(pred, int(na), int(nb))  # a -> ... -> b
                break
        if nodes is None:
            return None
        pts = np.concatenate([a[None], self.node_xy(nodes), b[None]])
        res = self.resolution
        free_near = np.array([[a[0], a[1], oa + res], [b[0], b[1], ob + res]])
        keep = [0]
        i = 0
        last = pts.shape[0] - 1
        while i < last:
            js = np.arange(i + 1, last + 1)
            clear = self.segment_clear(np.broadcast_to(pts[i], (js.size, 2)), pts[js], free_near)
            clear[0] = True  # consecutive path points are always connected
            i = int(js[np.flatnonzero(clear)[-1]])
            keep.append(i)
        return pts[keep].copy()

    def route_through(self, points_xy: np.ndarray) -> np.ndarray | None:
        """Concatenated route visiting ``points_xy`` in order, None if any leg fails."""
        pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
        if pts.shape[0] == 0:
            return None
        if pts.shape[0] == 1:
            return pts.copy()
        legs: list[np.ndarray] = []
        for i in range(pts.shape[0] - 1):  # a handful of legs
            leg = self.route(pts[i], pts[i + 1])
            if leg is None:
                return None
            legs.append(leg if i == 0 else leg[1:])
        return np.concatenate(legs)
