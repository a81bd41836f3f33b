"""Occupancy grids painted from rectangles, shared by the generation and planning tests.

Why a module of its own: three test modules each carried the same painter (cell centres in world
coordinates, a state per rectangle list, later lists over earlier ones), and they drifted only in the
margin around the world.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from center.mapping import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

Rect = tuple[float, float, float, float]
"""(x0, y0, x1, y1) in world metres: cells whose centre lies in [x0, x1) x [y0, y1)."""


def cell_centres(grid: OccupancyGrid) -> np.ndarray:
    """(H, W, 2) world coordinates of every cell centre of ``grid``."""
    h, w = grid.shape
    yy, xx = np.mgrid[0:h, 0:w]
    return grid.cell_to_world(yy, xx)


def rect_mask(centres: np.ndarray, rect: Rect) -> np.ndarray:
    """Cells (by their centres, from :func:`cell_centres`) inside ``rect``."""
    x0, y0, x1, y1 = rect
    x, y = centres[..., 0], centres[..., 1]
    return (x >= x0) & (x < x1) & (y >= y0) & (y < y1)


def rect_grid(width: float, height: float, free_rects: Iterable[Rect], wall_rects: Iterable[Rect],
              unknown_rects: Iterable[Rect] = (), margin_m: float = 8.0, resolution_m: float = 0.05) -> OccupancyGrid:
    """World [0, width] x [0, height] in a grid ``margin_m`` wider than its longer side, centred on it:
    everything unknown, then ``free_rects`` painted free, then ``wall_rects`` occupied, then
    ``unknown_rects`` unknown again."""
    grid = OccupancyGrid(resolution=resolution_m, extent_m=max(width, height) + margin_m,
                         center_xy=(width / 2, height / 2))
    centres = cell_centres(grid)
    states = np.full(grid.shape, UNKNOWN, dtype=np.int8)
    for rects, value in ((free_rects, FREE), (wall_rects, OCCUPIED), (unknown_rects, UNKNOWN)):
        for rect in rects:
            states[rect_mask(centres, rect)] = value
    grid.set_states(states)
    return grid
