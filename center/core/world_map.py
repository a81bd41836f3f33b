"""The center's 2D map, fused from every robot's lidar scans and depth frames.

Two log-odds layers are kept apart and combined on demand: the lidar layer (a plane at the lidar's
height) and the depth layer (the floor band and the obstacle band of back-projected depth points). A
cell is occupied if either layer says so — the lidar sees under a table, the head camera sees its top,
and the robot must not drive there — free if either says free and neither occupied, else unknown.
Other robots' bodies, at their reported poses, are masked out of every update.

Depth specks — an occupied patch of at most ``SPECK_MAX_CELLS`` cells that only the depth layer holds,
where the lidar layer sees free floor, backed by no more than ``SPECK_MAX_LOGODDS`` (about two hits) — are
left out of the combination: one outlier return (depth noise, the edge of a robot whose pose was a
moment old) paints such a cell and nothing ever clears it, since the camera rarely looks at the same
floor cell again; in a doorway, inflated by the robot radius, it closed a room off and ended an
exploration mission at 75 % explored. Real obstacles above the lidar's plane (table tops, seats) are
larger, and thin real ones are hit frame after frame.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from protocol import DepthFrame, LidarScan

from ..generation.frontiers import filter_frontier_segments
from ..mapping.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, unknown_pockets
from ..mapping.segmentation import frame_points_grid
from ..planning.grid_paths import PlanningGrid
from .params import MissionParams

SPECK_MAX_CELLS = 2
SPECK_MAX_LOGODDS = 1.7


def depth_frame_points(frame: DepthFrame, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """Back-project a depth frame to world points (N, 3); returns (camera position, points)."""
    grid = frame_points_grid(frame, stride).reshape(-1, 3)
    pose = np.asarray(frame.camera_pose, dtype=np.float64)
    return pose[:3, 3].copy(), grid[np.isfinite(grid[:, 2])]


@dataclass
class MapSnapshot:
    """The combined map at one instant, with what planning derives from it (computed once)."""

    grid: OccupancyGrid
    robot_radius: float
    planning_resolution: float
    trail: np.ndarray | None = None
    """(N, 2) points robot centres drove through (``PlanningGrid.from_occupancy``'s ``trail``)."""
    cut_corners: bool = False
    """Diagonal steps may cut corners (``PlanningGrid.from_occupancy``; ``MissionParams.relaxed_corner_cut``)."""
    unseen_of: Callable[[OccupancyGrid], np.ndarray] | None = None
    """Finds the free cells of a grid beside obstacles no camera saw (``WorldMap.unseen_obstacle_cells``);
    None: ``MissionParams.unseen_obstacle_targets`` is off."""
    _cache: dict[str, object] = field(default_factory=dict)

    @property
    def unseen(self) -> np.ndarray | None:
        """(N, 2) free cells beside obstacles no camera saw: exploration targets once the frontier yields no
        task. Found on first use only: most snapshots (reroutes, steals, rounds with frontier tasks) never
        ask, and the search dilates the whole known window."""
        if self.unseen_of is None:
            return None
        if "unseen" not in self._cache:
            self._cache["unseen"] = self.unseen_of(self.grid)
        return self._cache["unseen"]  # type: ignore[return-value]

    @cached_property
    def planning(self) -> PlanningGrid:
        return PlanningGrid.from_occupancy(self.grid, robot_radius=self.robot_radius,
                                           coarse_resolution=self.planning_resolution, trail=self.trail,
                                           cut_corners=self.cut_corners)


def fill_small_unknown_holes(grid: OccupancyGrid, max_area_m2: float) -> int:
    """Mark unknown components smaller than ``max_area_m2`` that touch no occupied cell as free.

    Only holes enclosed by free space qualify (a component touching the known window's border or an
    occupied cell may be real unexplored space or the inside of an obstacle). Returns cells filled.
    """
    win = grid.known_bbox()
    if win is None or max_area_m2 <= 0:
        return 0
    st = grid.state(win)
    unknown = st == UNKNOWN
    labels, sizes, edge = unknown_pockets(st)
    if sizes.size == 1:
        return 0
    near_occupied = ndimage.binary_dilation(st == OCCUPIED, structure=np.ones((3, 3), bool))
    bad = edge.copy()
    bad[np.unique(labels[near_occupied & unknown])] = True
    small = sizes * grid.resolution**2 <= max_area_m2
    fill = small & ~bad
    fill[0] = False
    mask = fill[labels]
    if not mask.any():
        return 0
    window = grid.logodds[win[0] : win[1], win[2] : win[3]]
    window[mask] = grid.params.l_min
    return int(mask.sum())


class WorldMap:
    def __init__(self, params: MissionParams) -> None:
        self.params = params
        res, ext = params.map_resolution_m, params.map_extent_m
        self.lidar = OccupancyGrid(res, ext)
        self.depth = OccupancyGrid(res, ext)
        self._combined = OccupancyGrid(res, ext)
        self._version = 0
        self._combined_version = -1
        self._robot_discs = np.zeros((0, 3))

    @property
    def nbytes(self) -> int:
        """Bytes of the fixed-extent occupancy grids (allocated once, at the start)."""
        return int(sum(g.logodds.nbytes for g in (self.lidar, self.depth, self._combined)))

    def integrate_lidar(self, scan: LidarScan, exclude: np.ndarray) -> None:
        self.lidar.integrate_lidar(scan.pose.x, scan.pose.y, scan.pose.theta, scan.angles, scan.ranges,
                                   scan.max_range, exclude_discs=exclude)
        self._version += 1

    def integrate_depth(self, frame: DepthFrame, exclude: np.ndarray) -> None:
        origin, points = depth_frame_points(frame, self.params.depth_stride)
        if len(points) == 0:
            return
        self.depth.integrate_points(origin, points, exclude_discs=exclude, max_range=frame.max_range)
        self._version += 1

    def _window(self) -> tuple[int, int, int, int] | None:
        a, b = self.lidar.touched_window(), self.depth.touched_window()
        if a is None:
            return b
        if b is None:
            return a
        return (min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3]))

    def combined(self) -> OccupancyGrid:
        """The fused grid (recomputed only when a scan arrived since the last call)."""
        if self._combined_version != self._version:
            win = self._window()
            if win is not None:
                a, b = self.lidar.state(win), self.depth.state(win)
                b_occ = (b == OCCUPIED) & ~self._depth_specks(a, b, win)
                st = np.full(a.shape, UNKNOWN, dtype=np.int8)
                st[(a == FREE) | (b == FREE)] = FREE
                st[(a == OCCUPIED) | b_occ] = OCCUPIED
                self._combined.set_states(st, win)
            self._combined_version = self._version
        return self._combined

    def _depth_specks(self, lidar: np.ndarray, depth: np.ndarray, win: tuple[int, int, int, int]) -> np.ndarray:
        """Depth-only occupied specks over lidar-free floor (module docstring), as a mask of the window."""
        only = (depth == OCCUPIED) & (lidar == FREE)
        if not only.any():
            return only
        labels, n = ndimage.label(only, structure=np.ones((3, 3), dtype=bool))
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        weak = self.depth.logodds[win[0] : win[1], win[2] : win[3]] <= SPECK_MAX_LOGODDS
        strong = np.bincount(labels.ravel(), weights=(only & ~weak).ravel(), minlength=n + 1) > 0
        small = (sizes <= SPECK_MAX_CELLS) & ~strong
        small[0] = False
        return small[labels]

    def snapshot(self, robot_discs: np.ndarray | None = None, obstacle_discs: np.ndarray | None = None,
                 trail_points: np.ndarray | None = None, cut_corners: bool = False) -> MapSnapshot:
        """A copy of the fused map to plan on; robots' own footprints count as free floor, and
        ``obstacle_discs`` (contacts no sensor mapped, center/core/bumps.py) as occupied. The planning
        cells holding ``trail_points`` (where robot centres drove) count as traversable
        (``PlanningGrid.from_occupancy``'s ``trail``), except within a robot radius of a contact: a robot
        stopped against something on its trail was sent the same way again and again (94 tasks failed
        within 0.4 s of each other on a large mission) while the trail kept the spot open.

        Small unknown holes inside known space (the shadows other robots cast on a lidar, gaps between
        beams) are filled as free: left unknown, the planner would inflate them by the robot radius and
        cut the free space into islands, and the frontier detector would send robots to look at them.
        """
        grid = self.combined().copy()
        if robot_discs is not None and len(robot_discs):
            grid.mark_free_discs(robot_discs)
        if obstacle_discs is not None and len(obstacle_discs):
            grid.mark_occupied_discs(obstacle_discs)
            if trail_points is not None and len(trail_points):
                trail_points = _off_contacts(trail_points, obstacle_discs, self.params.robot_radius_m)
        fill_small_unknown_holes(grid, self.params.hole_max_m2)
        unseen_of = self.unseen_obstacle_cells if self.params.unseen_obstacle_targets else None
        return MapSnapshot(grid, self.params.robot_radius_m, self.params.planning_resolution_m, trail_points,
                           cut_corners, unseen_of)

    def unseen_obstacle_cells(self, grid: OccupancyGrid) -> np.ndarray:
        """(N, 2) world xy of the free cells of ``grid`` beside obstacles the lidar found and no depth frame saw.

        Why: exploration is done when the map has no frontier, and the lidar (10 m) clears floor twice as
        far as the head camera (5 m) sees. An object against a far wall can then end a mission unseen by
        any camera, with the whole floor known: on small seed 5 a shelf and a lamp (O-Comp 0 each) stood
        where the robots turned back 5 m short of the wall. An obstacle cell of the lidar layer counts as
        seen when the depth layer knows a cell within ``unseen_tolerance_m`` of it (an obstacle point or
        floor seen through it); unseen runs shorter than ``unseen_min_length_m`` across are left out (a
        chair leg between two beams)."""
        win = self.lidar.touched_window()
        if win is None:
            return np.zeros((0, 2))
        structure = np.ones((3, 3), dtype=bool)
        occupied = self.lidar.state(win) == OCCUPIED
        known = self.depth.state(win) != UNKNOWN
        steps = int(np.ceil(self.params.unseen_tolerance_m / self.lidar.resolution - 1e-9))
        if steps > 0 and known.any():
            known = ndimage.binary_dilation(known, structure=structure, iterations=steps)
        unseen = filter_frontier_segments(occupied & ~known, self.lidar.resolution, self.params.unseen_min_length_m)
        if not unseen.any():
            return np.zeros((0, 2))
        beside = (grid.state(win) == FREE) & ndimage.binary_dilation(unseen, structure=structure)
        iy, ix = np.nonzero(beside)
        return grid.cell_to_world(iy + win[0], ix + win[2])

    def state(self) -> tuple[np.ndarray, tuple[int, int, int, int] | None]:
        grid = self.combined()
        win = grid.known_bbox()
        return (grid.state(win) if win is not None else np.zeros((0, 0), np.int8)), win

    def known_at(self, xy: np.ndarray) -> np.ndarray:
        """Bool per point: the fused map knows the cell (free or occupied)."""
        grid = self.combined()
        iy, ix = grid.world_to_cell(np.asarray(xy, dtype=np.float64))
        ok = grid.in_bounds(iy, ix)
        out = np.zeros(len(iy), dtype=bool)
        st = grid.logodds[iy[ok], ix[ok]]
        p = grid.params
        out[ok] = (st < p.free_threshold) | (st > p.occupied_threshold)
        return out

    def known_free_area_m2(self) -> float:
        return self.combined().known_free_area_m2()

    def image(self, margin_cells: int = 20) -> tuple[np.ndarray, tuple[float, float, float, float]]:
        """RGB of the known part (y up) and its extent (xmin, xmax, ymin, ymax) for imshow."""
        grid = self.combined()
        win = grid.known_bbox()
        h, w = grid.shape
        if win is None:
            c = h // 2
            win = (c - 20, c + 20, c - 20, c + 20)
        win = (max(0, win[0] - margin_cells), min(h, win[1] + margin_cells),
               max(0, win[2] - margin_cells), min(w, win[3] + margin_cells))
        rgb = grid.to_rgb(win)
        r = grid.resolution
        extent = (grid.origin_x + win[2] * r, grid.origin_x + win[3] * r,
                  grid.origin_y + win[0] * r, grid.origin_y + win[1] * r)
        return rgb, extent


def _off_contacts(points: np.ndarray, discs: np.ndarray, radius: float) -> np.ndarray:
    """``points`` (N, 2) farther than ``radius`` from every disc (K, 3: x, y, r): one KD-tree query over
    the trail's cells instead of a pass per disc (up to ``MAX_BUMPS`` of them, every planning round)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    d = np.asarray(discs, dtype=np.float64).reshape(-1, 3)
    near = cKDTree(points).query_ball_point(d[:, :2], d[:, 2] + radius)
    hit = np.unique(np.concatenate([np.asarray(n, dtype=np.int64) for n in near])) if len(near) else []
    keep = np.ones(len(points), dtype=bool)
    keep[hit] = False
    return points[keep]
