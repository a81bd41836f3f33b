"""Pre-split a scene's reachable floor into connected regions, one per isolated robot (NBO x4).

The paper's NBO x4 assumes "extra prior knowledge of the scene structure" to cut the scene into sub-regions
that robots explore on their own. A cut by straight-line distance (a Voronoi split of k-means centres)
hands a robot rooms whose only door lies in another robot's region: its own map never reaches them, the
other robot's tasks stop at its border, and those rooms are never scanned (large seed 0: 12 % of the floor
and a quarter of the objects). This split measures distance *along the floor* (shortest paths on the
reachable cells, as Lloyd's k-means on a graph), so every region is one connected piece that its robot
can explore from its start without crossing anyone else's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.cluster.vq import kmeans2
from scipy.sparse.csgraph import dijkstra

from ..scenes import Scene

BLOCK_M = 0.25
"""Side of the cells the split works on. Reachable robot-centre cells on either side of a wall are at
least two robot radii (0.6 m) apart, more than any two points of 4-adjacent blocks (0.56 m): the coarse
graph never joins two sides of a wall."""


@dataclass(frozen=True)
class RegionSplit:
    """``centres`` (K, 2): each region's seed; ``poses`` (K, 3): each robot's start, in its own region;
    ``points`` (M, 2) and ``labels`` (M,): the region of every reachable block (what a mission's
    ``region_points`` / ``region_labels`` take: a place belongs to the region of its nearest point)."""

    centres: np.ndarray
    poses: np.ndarray
    points: np.ndarray
    labels: np.ndarray

    def area_m2(self) -> np.ndarray:
        """(K,) floor area of each region."""
        return np.bincount(self.labels, minlength=len(self.centres)) * BLOCK_M**2


def split_regions(scene: Scene, count: int, seed: int = 0, robot_radius: float = 0.3,
                  iterations: int = 20, restarts: int = 8) -> RegionSplit:
    """Cut the floor reachable from the scene's start into ``count`` connected regions of similar size.

    Lloyd's iterations settle in a local optimum that depends on the start, and an isolated fleet takes
    as long as its largest region: of ``restarts`` starts (seeded from ``seed``), the split whose largest
    region is smallest is kept.
    """
    if count < 1:
        raise ValueError("count must be >= 1")
    gt = scene.ground_truth(robot_radius=robot_radius)
    factor = max(1, round(BLOCK_M / gt.resolution))
    h, w = gt.reachable.shape
    hb, wb = -(-h // factor), -(-w // factor)
    padded = np.zeros((hb * factor, wb * factor), dtype=bool)
    padded[:h, :w] = gt.reachable
    blocks = padded.reshape(hb, factor, wb, factor).any(axis=(1, 3))
    iy, ix = np.nonzero(blocks)
    if len(iy) < count:
        raise ValueError(f"scene {scene.name} has too little reachable floor for {count} regions")
    block = gt.resolution * factor
    points = np.column_stack([gt.origin[0] + (ix + 0.5) * block, gt.origin[1] + (iy + 0.5) * block])
    graph = _grid_graph(blocks, iy, ix)
    best: tuple[np.ndarray, np.ndarray] | None = None
    for attempt in range(max(1, restarts)):
        sources, labels = _lloyd(graph, points, count, seed * 1000 + attempt, iterations)
        if best is None or np.bincount(labels, minlength=count).max() < np.bincount(best[1], minlength=count).max():
            best = (sources, labels)
    sources, labels = best
    poses = np.zeros((count, 3))
    fy, fx = np.nonzero(gt.reachable)
    fine = np.column_stack([gt.origin[0] + (fx + 0.5) * gt.resolution, gt.origin[1] + (fy + 0.5) * gt.resolution])
    for k in range(count):
        poses[k, :2] = fine[int(np.argmin(np.linalg.norm(fine - points[sources[k]], axis=1)))]
    return RegionSplit(points[sources].copy(), poses, points, labels)


def _lloyd(graph: sparse.csr_matrix, points: np.ndarray, count: int, seed: int, iterations: int
           ) -> tuple[np.ndarray, np.ndarray]:
    """k-means along the graph from a k-means++ start: (source node per region, region per node)."""
    centres, _ = kmeans2(points, count, seed=seed, minit="++")
    sources = _distinct_nearest(points, centres)
    labels = _nearest_source(graph, points, sources)
    for _ in range(iterations):
        moved = sources.copy()
        for k in range(count):
            mine = np.flatnonzero(labels == k)
            moved[k] = mine[int(np.argmin(np.linalg.norm(points[mine] - points[mine].mean(axis=0), axis=1)))]
        if np.array_equal(moved, sources):
            break
        sources = moved
        labels = _nearest_source(graph, points, sources)
    return sources, labels


def _nearest_source(graph: sparse.csr_matrix, points: np.ndarray, sources: np.ndarray) -> np.ndarray:
    """(N,) index into ``sources`` of the source nearest each node along the graph."""
    _, _, nearest = dijkstra(graph, directed=False, indices=sources, min_only=True, return_predecessors=True)
    order = np.argsort(sources)
    labels = order[np.clip(np.searchsorted(sources[order], nearest), 0, len(sources) - 1)]
    cut_off = nearest < 0  # joined to no source (not on one connected floor): the nearest by straight line
    if cut_off.any():
        labels[cut_off] = np.argmin(np.linalg.norm(points[cut_off, None] - points[sources][None], axis=2), axis=1)
    return labels


def _grid_graph(blocks: np.ndarray, iy: np.ndarray, ix: np.ndarray) -> sparse.csr_matrix:
    """4-neighbour graph (unit edges) on the set blocks, nodes in ``np.nonzero`` order."""
    index = np.full(blocks.shape, -1, dtype=np.int64)
    index[iy, ix] = np.arange(len(iy))
    rows, cols = [], []
    for dy, dx in ((0, 1), (1, 0)):
        a = index[: blocks.shape[0] - dy, : blocks.shape[1] - dx]
        b = index[dy:, dx:]
        both = (a >= 0) & (b >= 0)
        rows.append(a[both])
        cols.append(b[both])
    r, c = np.concatenate(rows), np.concatenate(cols)
    return sparse.csr_matrix((np.ones(len(r)), (r, c)), shape=(len(iy), len(iy)))


def _distinct_nearest(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """For each centre, the nearest point not already taken by an earlier centre."""
    taken: list[int] = []
    for c in centres:
        d = np.linalg.norm(points - c, axis=1)
        d[taken] = np.inf
        taken.append(int(np.argmin(d)))
    return np.array(taken, dtype=np.int64)
