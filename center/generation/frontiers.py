"""Frontier extraction and farthest-point sampling (paper section 4.1, first step).

The paper extracts frontiers with the Canny edge detector on the occupancy image.
On a three-valued map the only edges that matter for exploration are those between
known-free and unknown space; Canny's gradient + non-maximum suppression +
hysteresis on that image reduces to a one-cell-wide boundary.  We compute that
boundary directly and exactly: frontier cells are FREE cells with at least one
UNKNOWN cell in their 8-neighbourhood (``free & binary_dilation(unknown)``), which
is deterministic, parameter-free (no gradient thresholds) and places every frontier
on the free side, where a robot can actually stand.  Free/occupied edges (walls)
are deliberately not frontiers.  Connected frontier cells (8-connectivity) form
segments; segments whose bounding-box diagonal is shorter than a minimum length are
dropped, which plays the role of Canny's hysteresis in removing speckle edges.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from center.mapping.occupancy import FREE, UNKNOWN, OccupancyGrid, unknown_pockets

__all__ = [
    "frontier_mask",
    "filter_frontier_segments",
    "extract_frontier_cells",
    "farthest_point_sampling",
    "points_outside_discs",
]

_EIGHT = np.ones((3, 3), dtype=bool)


def frontier_mask(state: np.ndarray, min_unknown_cells: int = 0) -> np.ndarray:
    """FREE cells 8-adjacent to UNKNOWN cells; cells beyond the array are not unknown.

    ``min_unknown_cells``: only unknown pockets (8-connected) of at least this many cells count, or ones
    touching the array's edge (they go on into the unknown beyond). A bed or a sofa seen from a head
    camera maps as a field of free, occupied and unknown cells a few cells each; every free cell next to
    one of its pockets is a frontier that no view will ever clear (what lies there is the inside of the
    furniture), and on small scenes a third of the exploration tasks, half of the last ones, went to such
    specks (session 11). A pocket smaller than a robot's footprint holds nothing a robot could explore.
    """
    unknown = state == UNKNOWN
    if min_unknown_cells > 1 and unknown.any():
        labels, sizes, edge = unknown_pockets(state)
        big = (sizes >= min_unknown_cells) | edge
        big[0] = False
        unknown = big[labels]
    return (state == FREE) & ndimage.binary_dilation(unknown, structure=_EIGHT, border_value=0)


def filter_frontier_segments(mask: np.ndarray, resolution: float, min_length_m: float) -> np.ndarray:
    """Keep 8-connected frontier segments whose bounding-box diagonal >= min_length_m.

    The diagonal (not the cell count) is used so a closed ring of frontier around a
    single unobserved cell (8 cells, but 3 cells across) counts as short.
    """
    labels, n = ndimage.label(mask, structure=_EIGHT)
    if n == 0:
        return np.zeros_like(mask, dtype=bool)
    iy, ix = np.nonzero(labels)
    lab = labels[iy, ix]
    idx = np.arange(1, n + 1)
    y_min = ndimage.minimum(iy, lab, idx)
    y_max = ndimage.maximum(iy, lab, idx)
    x_min = ndimage.minimum(ix, lab, idx)
    x_max = ndimage.maximum(ix, lab, idx)
    diag = np.hypot(np.asarray(y_max) - y_min + 1, np.asarray(x_max) - x_min + 1) * resolution
    keep_label = np.concatenate([[False], diag >= min_length_m])
    return keep_label[labels]


def points_outside_discs(xy: np.ndarray, discs: np.ndarray | None) -> np.ndarray:
    """Bool per (N, 2) point: not inside any (x, y, radius) disc."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if discs is None or len(discs) == 0 or xy.shape[0] == 0:
        return np.ones(xy.shape[0], dtype=bool)
    d = np.asarray(discs, dtype=np.float64).reshape(-1, 3)
    dx = xy[:, None, 0] - d[None, :, 0]
    dy = xy[:, None, 1] - d[None, :, 1]
    return ~np.any(dx * dx + dy * dy <= d[None, :, 2] ** 2, axis=1)


def extract_frontier_cells(
    grid: OccupancyGrid,
    min_length_m: float,
    blocked: np.ndarray | None = None,
    min_unknown_m2: float = 0.0,
) -> np.ndarray:
    """(F0, 2) world xy (cell centres) of frontier cells, in row-major scan order.

    Works on the known bounding box padded by one cell, so cost scales with explored
    area, not with the grid extent.  Cells inside ``blocked`` discs are removed after
    segment filtering (a partly blocked segment keeps its unblocked part). Unknown pockets smaller
    than ``min_unknown_m2`` make no frontier (:func:`frontier_mask`).
    """
    bbox = grid.known_bbox()
    if bbox is None:
        return np.empty((0, 2))
    h, w = grid.shape
    win = (max(bbox[0] - 1, 0), min(bbox[1] + 1, h), max(bbox[2] - 1, 0), min(bbox[3] + 1, w))
    st = grid.state(win)
    min_cells = int(np.ceil(min_unknown_m2 / grid.resolution**2)) if min_unknown_m2 > 0 else 0
    mask = filter_frontier_segments(frontier_mask(st, min_cells), grid.resolution, min_length_m)
    iy, ix = np.nonzero(mask)
    xy = grid.cell_to_world(iy + win[0], ix + win[2])
    return xy[points_outside_discs(xy, blocked)]


def farthest_point_sampling(
    points: np.ndarray,
    spacing: float,
    start_xy: np.ndarray | None = None,
    max_points: int | None = None,
) -> np.ndarray:
    """Indices of a farthest-point subset with pairwise distance >= ``spacing``.

    Deterministic: starts at the point nearest ``start_xy`` (first point in input order
    when None or on ties), then repeatedly adds the point farthest from the selected
    set until every point is within ``spacing`` of it (or ``max_points`` reached).
    One vectorised distance update per selected point.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] == 0:
        return np.empty(0, dtype=np.int64)
    if spacing <= 0:
        raise ValueError(f"spacing must be > 0, got {spacing}")
    cap = pts.shape[0] if max_points is None else max(1, int(max_points))
    if start_xy is None:
        first = 0
    else:
        s = np.asarray(start_xy, dtype=np.float64).reshape(2)
        first = int(np.argmin(np.hypot(pts[:, 0] - s[0], pts[:, 1] - s[1])))
    chosen = [first]
    min_d = np.hypot(pts[:, 0] - pts[first, 0], pts[:, 1] - pts[first, 1])
    while len(chosen) < cap:
        j = int(np.argmax(min_d))
        if min_d[j] < spacing:
            break
        chosen.append(j)
        np.minimum(min_d, np.hypot(pts[:, 0] - pts[j, 0], pts[:, 1] - pts[j, 1]), out=min_d)
    return np.asarray(chosen, dtype=np.int64)
