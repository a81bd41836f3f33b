"""2D log-odds occupancy grid fused from robot lidar scans and depth frames.

Design choices (why):

* **Fixed large extent.**  The center does not know the scene size in advance
  (scenes are up to ~30 m x 30 m), so the grid covers ``extent_m`` (default 64 m)
  centred on ``center_xy``.  At 0.05 m that is 1280 x 1280 float32 = 6.5 MB, far below
  the 100 MB budget, and avoids the bookkeeping of chunked growth.  Heavy operations
  (state thresholding for planning/frontiers, bounding boxes) work on the *touched
  window*: the bounding box of every cell ever updated, maintained incrementally.
  Measurements outside the extent are silently dropped.
* **Array convention.** ``logodds[iy, ix]``; cell (iy, ix) covers
  ``x in [origin_x + ix*res, origin_x + (ix+1)*res)`` and likewise for y, with
  ``(origin_x, origin_y)`` the world position of the lower-left corner of cell (0, 0).
  Row index grows with +y, so an image of the raw array appears upside-down;
  :meth:`OccupancyGrid.to_rgb` flips rows so that y points up when displayed.
* **Wall persistence.**  Hits weigh more than misses and log-odds are clamped, a cell
  is updated at most once per scan and hits win over misses in the same scan.  In
  addition, a cell that is currently OCCUPIED never receives a miss from the last
  ``protect_tail_m`` of a beam that ends in a hit: that is exactly where grazing
  beams run along a wall surface before terminating on it, so repeated grazing cannot
  erase thin walls, while beams that pass clearly *through* a cell still clear
  spurious obstacles.
* **Other robots are never mapped.**  ``exclude_discs`` rows (x, y, radius) are other
  robots' bodies at their reported poses; discs are grown by ``exclude_margin_m``
  (beams hit the body surface, reported poses lag) and no sample inside a grown disc
  updates the map (no hit, no miss).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from center.mapping.raycast2d import cell_to_xy, sample_segments, xy_to_cell

__all__ = ["UNKNOWN", "FREE", "OCCUPIED", "OccupancyParams", "OccupancyGrid", "unknown_pockets"]

UNKNOWN: int = 0
FREE: int = 1
OCCUPIED: int = 2

Window = tuple[int, int, int, int]  # (iy0, iy1, ix0, ix1), half-open


def unknown_pockets(state: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """8-connected components of UNKNOWN cells in a state window: (labels, cells per label, touches the
    window's edge per label), label 0 being the known cells. A component on the edge may go on into the
    unknown beyond the window, so its size says nothing of the pocket's."""
    labels, n = ndimage.label(state == UNKNOWN, structure=np.ones((3, 3), dtype=bool))
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    edge = np.zeros(n + 1, dtype=bool)
    edge[np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))] = True
    edge[0] = False
    return labels, sizes, edge


@dataclass(frozen=True)
class OccupancyParams:
    """Log-odds sensor model.  Hits must weigh more than misses so walls survive.

    ``free_threshold`` (-0.35) is above ``l_miss`` (-0.4) so a single clear observation
    marks a cell free (areas seen once by a depth-only explorer must count as explored),
    while one hit (+0.85) immediately exceeds ``occupied_threshold``.  With the clamp at
    +-4, an established wall needs ~11 unprotected misses to flip; the tail protection
    (see module docstring) removes the grazing-beam ones.
    """

    l_hit: float = 0.85
    l_miss: float = -0.4
    l_min: float = -4.0
    l_max: float = 4.0
    occupied_threshold: float = 0.6
    free_threshold: float = -0.35
    protect_tail_m: float = 0.25
    max_points: int = 20_000
    exclude_margin_m: float = 0.1

    def __post_init__(self) -> None:
        if not self.l_hit > 0:
            raise ValueError(f"l_hit must be > 0, got {self.l_hit}")
        if not self.l_miss < 0:
            raise ValueError(f"l_miss must be < 0, got {self.l_miss}")
        if not self.l_hit > -self.l_miss:
            raise ValueError("l_hit must outweigh |l_miss| so walls are not erased by grazing rays")
        if not (self.l_min < self.free_threshold < 0 < self.occupied_threshold < self.l_max):
            raise ValueError(
                "need l_min < free_threshold < 0 < occupied_threshold < l_max, got "
                f"{self.l_min}, {self.free_threshold}, {self.occupied_threshold}, {self.l_max}"
            )
        if self.protect_tail_m < 0:
            raise ValueError(f"protect_tail_m must be >= 0, got {self.protect_tail_m}")
        if self.exclude_margin_m < 0:
            raise ValueError(f"exclude_margin_m must be >= 0, got {self.exclude_margin_m}")
        if self.max_points < 1:
            raise ValueError(f"max_points must be >= 1, got {self.max_points}")


def _as_discs(exclude_discs: np.ndarray | None) -> np.ndarray:
    if exclude_discs is None:
        return np.empty((0, 3))
    d = np.asarray(exclude_discs, dtype=np.float64).reshape(-1, 3)
    if np.any(d[:, 2] < 0):
        raise ValueError("exclude_discs radii must be >= 0")
    return d


def _in_discs(x: np.ndarray, y: np.ndarray, discs: np.ndarray) -> np.ndarray:
    """Boolean mask of points inside any disc (k is a handful of robots).

    One disc at a time, the full test only for the points within its radius along x (dx² > r² already
    fails it): the (N, k) temporaries of testing every beam sample against every robot took 4.7 s of the
    10 s a medium lockstep mission spent carving its occupancy grids; this takes about a tenth of that,
    with the same result."""
    out = np.zeros(x.shape, dtype=bool)
    if discs.shape[0] == 0 or x.size == 0:
        return out
    for (cx, cy), r2 in zip(discs[:, :2], discs[:, 2] ** 2, strict=True):
        dx = x - cx
        near = np.flatnonzero(dx * dx <= r2)
        if len(near):
            ndx, ndy = dx[near], y[near] - cy
            out[near] |= ndx * ndx + ndy * ndy <= r2
    return out


@dataclass(eq=False)
class OccupancyGrid:
    """Fixed-extent 2D log-odds occupancy grid (z up, metres).  See module docstring."""

    resolution: float = 0.05
    extent_m: float = 64.0
    center_xy: tuple[float, float] = (0.0, 0.0)
    params: OccupancyParams = field(default_factory=OccupancyParams)
    logodds: np.ndarray = field(init=False, repr=False)
    origin_x: float = field(init=False)
    origin_y: float = field(init=False)
    _touched: Window | None = field(init=False, default=None, repr=False)

    def __post_init__(self) -> None:
        if not self.resolution > 0:
            raise ValueError(f"resolution must be > 0, got {self.resolution}")
        if not self.extent_m > self.resolution:
            raise ValueError(f"extent_m must exceed resolution, got {self.extent_m}")
        n = int(np.ceil(self.extent_m / self.resolution))
        if n * n * 4 > 100e6:
            raise ValueError(f"grid of {n}x{n} cells exceeds the 100 MB budget")
        self.logodds = np.zeros((n, n), dtype=np.float32)
        self.origin_x = float(self.center_xy[0]) - n * self.resolution / 2.0
        self.origin_y = float(self.center_xy[1]) - n * self.resolution / 2.0

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        return self.logodds.shape  # type: ignore[return-value]

    def world_to_cell(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(..., 2) world xy -> (iy, ix) int64 arrays (may be out of bounds; see in_bounds)."""
        xy = np.asarray(xy, dtype=np.float64)
        return xy_to_cell(xy[..., 0], xy[..., 1], self.origin_x, self.origin_y, self.resolution)

    def cell_to_world(self, iy: np.ndarray, ix: np.ndarray) -> np.ndarray:
        """Cell indices -> (..., 2) world xy of the cell centres."""
        return cell_to_xy(iy, ix, self.origin_x, self.origin_y, self.resolution)

    def in_bounds(self, iy: np.ndarray, ix: np.ndarray) -> np.ndarray:
        h, w = self.shape
        return (iy >= 0) & (iy < h) & (ix >= 0) & (ix < w)

    # ------------------------------------------------------------------ states
    def state(self, window: Window | None = None) -> np.ndarray:
        """int8 states (UNKNOWN=0, FREE=1, OCCUPIED=2), full grid or a (iy0, iy1, ix0, ix1) window."""
        lo = self.logodds if window is None else self.logodds[window[0] : window[1], window[2] : window[3]]
        out = np.zeros(lo.shape, dtype=np.int8)
        out[lo < self.params.free_threshold] = FREE
        out[lo > self.params.occupied_threshold] = OCCUPIED
        return out

    def touched_window(self) -> Window | None:
        """Bounding window of every cell ever updated (superset of known cells)."""
        return self._touched

    def known_bbox(self) -> Window | None:
        """Half-open cell bounds (iy0, iy1, ix0, ix1) of non-UNKNOWN cells, None if nothing known."""
        if self._touched is None:
            return None
        y0, y1, x0, x1 = self._touched
        known = self.state(self._touched) != UNKNOWN
        rows = np.flatnonzero(known.any(axis=1))
        if rows.size == 0:
            return None
        cols = np.flatnonzero(known.any(axis=0))
        return (y0 + int(rows[0]), y0 + int(rows[-1]) + 1, x0 + int(cols[0]), x0 + int(cols[-1]) + 1)

    def known_free_area_m2(self) -> float:
        if self._touched is None:
            return 0.0
        return float(np.count_nonzero(self.state(self._touched) == FREE)) * self.resolution**2

    # ------------------------------------------------------------------ updates
    def _grow_touched(self, iy: np.ndarray, ix: np.ndarray) -> None:
        if iy.size == 0:
            return
        w = (int(iy.min()), int(iy.max()) + 1, int(ix.min()), int(ix.max()) + 1)
        if self._touched is None:
            self._touched = w
        else:
            t = self._touched
            self._touched = (min(t[0], w[0]), max(t[1], w[1]), min(t[2], w[2]), max(t[3], w[3]))

    def _integrate_segments(
        self,
        p0: np.ndarray,
        p1: np.ndarray,
        hit: np.ndarray,
        end_free: np.ndarray,
        exclude_discs: np.ndarray | None,
    ) -> None:
        """Core update: carve free along p0->p1 (exclusive), then hit or free the end cell.

        Each cell gets at most one update per call; hits override misses; currently
        occupied cells inside the protected tail of a hit beam are not decremented.
        """
        discs = _as_discs(exclude_discs).copy()
        discs[:, 2] += self.params.exclude_margin_m  # body-surface hits and pose error
        res = self.resolution
        s = sample_segments(p0, p1, step=res / 2.0)
        tail = hit[s.seg] & (s.remaining < self.params.protect_tail_m)
        # Cells carved free: samples strictly before each end point, plus free end points.
        fx = np.concatenate([s.x, p1[end_free, 0]])
        fy = np.concatenate([s.y, p1[end_free, 1]])
        ftail = np.concatenate([tail, np.zeros(int(end_free.sum()), dtype=bool)])
        hx, hy = p1[hit, 0], p1[hit, 1]
        keep_f = ~_in_discs(fx, fy, discs)
        keep_h = ~_in_discs(hx, hy, discs)
        fx, fy, ftail = fx[keep_f], fy[keep_f], ftail[keep_f]
        hx, hy = hx[keep_h], hy[keep_h]
        fiy, fix = self.world_to_cell(np.stack([fx, fy], axis=-1))
        hiy, hix = self.world_to_cell(np.stack([hx, hy], axis=-1))
        fin = self.in_bounds(fiy, fix)
        hin = self.in_bounds(hiy, hix)
        fiy, fix, ftail = fiy[fin], fix[fin], ftail[fin]
        hiy, hix = hiy[hin], hix[hin]
        if fiy.size == 0 and hiy.size == 0:
            return
        all_y = np.concatenate([fiy, hiy])
        all_x = np.concatenate([fix, hix])
        y0, y1 = int(all_y.min()), int(all_y.max()) + 1
        x0, x1 = int(all_x.min()), int(all_x.max()) + 1
        win = self.logodds[y0:y1, x0:x1]
        shape = win.shape
        # Boolean scratch masks de-duplicate cells (equivalent to np.unique, but O(n)).
        hit_m = np.zeros(shape, dtype=bool)
        clear_m = np.zeros(shape, dtype=bool)
        tail_m = np.zeros(shape, dtype=bool)
        hit_m[hiy - y0, hix - x0] = True
        clear_m[fiy[~ftail] - y0, fix[~ftail] - x0] = True
        tail_m[fiy[ftail] - y0, fix[ftail] - x0] = True
        occupied = win > self.params.occupied_threshold
        miss_m = (clear_m | tail_m) & ~hit_m & ~(tail_m & occupied)
        win[hit_m] += self.params.l_hit
        win[miss_m] += self.params.l_miss
        np.clip(win, self.params.l_min, self.params.l_max, out=win)
        self._grow_touched(np.array([y0, y1 - 1]), np.array([x0, x1 - 1]))

    def integrate_lidar(
        self,
        x: float,
        y: float,
        theta: float,
        angles: np.ndarray,
        ranges: np.ndarray,
        max_range: float,
        exclude_discs: np.ndarray | None = None,
    ) -> None:
        """Fuse one planar scan taken at sensor pose (x, y, theta).

        ``angles`` are beam angles in the sensor frame (rad), ``ranges`` in metres.
        Finite ranges <= max_range give a hit at the end point; inf / > max_range beams
        carve free space up to ``max_range`` without a hit; nan / non-positive ranges
        are ignored.
        """
        if not max_range > 0:
            raise ValueError(f"max_range must be > 0, got {max_range}")
        angles = np.asarray(angles, dtype=np.float64).ravel()
        ranges = np.asarray(ranges, dtype=np.float64).ravel()
        if angles.shape != ranges.shape:
            raise ValueError(f"angles and ranges must match, got {angles.shape} and {ranges.shape}")
        valid = ~np.isnan(ranges) & (ranges > 0)
        angles, ranges = angles[valid], ranges[valid]
        hit = np.isfinite(ranges) & (ranges <= max_range)
        length = np.where(hit, ranges, max_range)
        a = theta + angles
        p1 = np.stack([x + length * np.cos(a), y + length * np.sin(a)], axis=-1)
        p0 = np.broadcast_to(np.array([x, y], dtype=np.float64), p1.shape)
        # Max-range beams: the end cell is seen free too (carve "including" the end).
        self._integrate_segments(p0, p1, hit, ~hit, exclude_discs)

    def integrate_points(
        self,
        sensor_xyz: np.ndarray,
        points: np.ndarray,
        floor_band: tuple[float, float] = (-0.05, 0.05),
        obstacle_band: tuple[float, float] = (0.08, 1.15),
        exclude_discs: np.ndarray | None = None,
        max_range: float = 5.0,
    ) -> None:
        """Fuse a depth frame back-projected to world points (N, 3), z up, floor at z=0.

        Obstacle-band points are hits with free space carved along the 2D ray from the
        sensor; floor-band points are free including their end cell; points between the
        bands, below the floor band or above the obstacle band are ignored (overhangs
        above the robot do not block a 2D planner; negative obstacles are not modelled).
        Points farther than ``max_range`` (2D) carve free space up to ``max_range``
        without a hit.  To stay fast, the frame is subsampled with a deterministic
        stride down to ``params.max_points``, end points are de-duplicated per cell and
        floor rays are reduced to the longest one per angular bin (the floor points
        themselves already mark the visible floor free; the rays only fill the blind
        zone in front of the camera).
        """
        if floor_band[0] >= floor_band[1] or obstacle_band[0] >= obstacle_band[1]:
            raise ValueError("bands must be (low, high) with low < high")
        if floor_band[1] > obstacle_band[0]:
            raise ValueError("floor_band must lie below obstacle_band")
        if not max_range > 0:
            raise ValueError(f"max_range must be > 0, got {max_range}")
        sensor_xyz = np.asarray(sensor_xyz, dtype=np.float64).ravel()
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if pts.shape[0] > self.params.max_points:
            stride = int(np.ceil(pts.shape[0] / self.params.max_points))
            pts = pts[::stride]
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        z = pts[:, 2]
        is_obs = (z >= obstacle_band[0]) & (z <= obstacle_band[1])
        is_floor = (z >= floor_band[0]) & (z <= floor_band[1])
        pts = pts[is_obs | is_floor]
        is_obs = is_obs[is_obs | is_floor]
        sx, sy = sensor_xyz[0], sensor_xyz[1]
        d = pts[:, :2] - np.array([sx, sy])
        dist = np.hypot(d[:, 0], d[:, 1])
        far = dist > max_range
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = np.where(far, max_range / np.maximum(dist, 1e-12), 1.0)
        end = np.array([sx, sy]) + d * scale[:, None]
        hit = is_obs & ~far
        # De-duplicate end points per fine cell (first point in frame order wins).
        iy, ix = self.world_to_cell(end)
        key = (iy - iy.min()) * (int(ix.max() - ix.min()) + 1) + (ix - ix.min()) if end.size else iy
        seg_p1: list[np.ndarray] = []
        seg_hit: list[np.ndarray] = []
        seg_free_end: list[np.ndarray] = []
        seg_zero: list[np.ndarray] = []
        if np.any(hit):
            _, first = np.unique(key[hit], return_index=True)
            seg_p1.append(end[hit][first])
            seg_hit.append(np.ones(first.size, dtype=bool))
            seg_free_end.append(np.zeros(first.size, dtype=bool))
            seg_zero.append(np.zeros(first.size, dtype=bool))
        free_pts = ~hit
        if np.any(free_pts):
            fe = end[free_pts]
            _, first = np.unique(key[free_pts], return_index=True)
            cells = fe[first]
            # Free end cells as zero-length segments (no carving, end cell marked free).
            seg_p1.append(cells)
            seg_hit.append(np.zeros(first.size, dtype=bool))
            seg_free_end.append(np.ones(first.size, dtype=bool))
            seg_zero.append(np.ones(first.size, dtype=bool))
            # Longest free ray per angular bin (bin width ~ res at max_range).
            ang = np.arctan2(fe[:, 1] - sy, fe[:, 0] - sx)
            bins = np.floor((ang + np.pi) / (self.resolution / max_range)).astype(np.int64)
            fd = np.hypot(fe[:, 0] - sx, fe[:, 1] - sy)
            order = np.lexsort((-fd, bins))
            _, first_in_bin = np.unique(bins[order], return_index=True)
            longest = fe[order[first_in_bin]]
            seg_p1.append(longest)
            seg_hit.append(np.zeros(longest.shape[0], dtype=bool))
            seg_free_end.append(np.ones(longest.shape[0], dtype=bool))
            seg_zero.append(np.zeros(longest.shape[0], dtype=bool))
        if not seg_p1:
            return
        p1 = np.concatenate(seg_p1)
        zero = np.concatenate(seg_zero)
        p0 = np.where(zero[:, None], p1, np.array([sx, sy]))
        self._integrate_segments(p0, p1, np.concatenate(seg_hit), np.concatenate(seg_free_end), exclude_discs)

    def mark_free_discs(self, discs: np.ndarray) -> None:
        """Force robots' own footprints to FREE: the floor a robot stands on is traversable
        by definition but may never have been observed (e.g. depth-only robots)."""
        self._force_discs(discs, free=True)

    def mark_occupied_discs(self, discs: np.ndarray) -> None:
        """Force discs to OCCUPIED: obstacles a robot ran into that no sensor mapped (center/core/bumps.py)."""
        self._force_discs(discs, free=False)

    def _force_discs(self, discs: np.ndarray, free: bool) -> None:
        d = _as_discs(discs)
        if d.shape[0] == 0:
            return
        res = self.resolution
        r = d[:, 2].max()
        iy0, ix0 = self.world_to_cell(np.array([d[:, 0].min() - r, d[:, 1].min() - r]))
        iy1, ix1 = self.world_to_cell(np.array([d[:, 0].max() + r, d[:, 1].max() + r]))
        h, w = self.shape
        iy0, ix0 = max(int(iy0), 0), max(int(ix0), 0)
        iy1, ix1 = min(int(iy1) + 1, h), min(int(ix1) + 1, w)
        if iy0 >= iy1 or ix0 >= ix1:
            return
        yy, xx = np.mgrid[iy0:iy1, ix0:ix1]
        cx = self.origin_x + (xx + 0.5) * res
        cy = self.origin_y + (yy + 0.5) * res
        inside = _in_discs(cx.ravel(), cy.ravel(), d).reshape(cx.shape)
        win = self.logodds[iy0:iy1, ix0:ix1]
        if free:
            win[inside] = np.minimum(win[inside], self.params.l_min)
        else:
            win[inside] = np.maximum(win[inside], self.params.l_max)
        self._grow_touched(yy[inside], xx[inside])

    # ------------------------------------------------------------------ export
    def copy(self) -> OccupancyGrid:
        g = OccupancyGrid(self.resolution, self.extent_m, self.center_xy, self.params)
        g.logodds[...] = self.logodds
        g._touched = self._touched
        return g

    def to_rgb(self, window: Window | None = None) -> np.ndarray:
        """uint8 (H, W, 3) image: unknown grey (128), free white, occupied black.

        Rows are flipped (``[::-1]``) so that +y points up when displayed with the usual
        image convention (row 0 at the top); column order is unchanged (+x right).
        """
        st = self.state(window)
        lut = np.array([[128, 128, 128], [255, 255, 255], [0, 0, 0]], dtype=np.uint8)
        return lut[st][::-1].copy()

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Plain arrays for persistence (np.savez); inverse of :meth:`from_arrays`."""
        p = self.params
        touched = np.array(self._touched if self._touched is not None else (-1, -1, -1, -1), dtype=np.int64)
        return {
            "logodds": self.logodds.copy(),
            "meta": np.array([self.resolution, self.extent_m, self.center_xy[0], self.center_xy[1]]),
            "params": np.array(
                [p.l_hit, p.l_miss, p.l_min, p.l_max, p.occupied_threshold, p.free_threshold,
                 p.protect_tail_m, float(p.max_points), p.exclude_margin_m]
            ),
            "touched": touched,
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> OccupancyGrid:
        meta = np.asarray(arrays["meta"], dtype=np.float64)
        pr = np.asarray(arrays["params"], dtype=np.float64)
        params = OccupancyParams(*[float(v) for v in pr[:7]], max_points=int(pr[7]), exclude_margin_m=float(pr[8]))
        g = cls(float(meta[0]), float(meta[1]), (float(meta[2]), float(meta[3])), params)
        lo = np.asarray(arrays["logodds"], dtype=np.float32)
        if lo.shape != g.logodds.shape:
            raise ValueError(f"logodds shape {lo.shape} does not match grid shape {g.logodds.shape}")
        g.logodds[...] = lo
        t = tuple(int(v) for v in np.asarray(arrays["touched"]).ravel())
        g._touched = None if t[0] < 0 else (t[0], t[1], t[2], t[3])
        return g

    def set_states(self, states: np.ndarray, window: Window | None = None) -> None:
        """Overwrite cells from an int8 state image (tests, map loading): FREE -> l_min,
        OCCUPIED -> l_max, UNKNOWN -> 0."""
        h, w = self.shape
        win = window if window is not None else (0, h, 0, w)
        st = np.asarray(states)
        if st.shape != (win[1] - win[0], win[3] - win[2]):
            raise ValueError(f"states shape {st.shape} does not match window {win}")
        vals = np.zeros(st.shape, dtype=np.float32)
        vals[st == FREE] = self.params.l_min
        vals[st == OCCUPIED] = self.params.l_max
        self.logodds[win[0] : win[1], win[2] : win[3]] = vals
        known = np.nonzero(st != UNKNOWN)
        self._grow_touched(known[0] + win[0], known[1] + win[2])
