"""Ground-truth free-space grid computed generically from any scene mesh.

Exploration metrics ("how much of the reachable floor was seen") and collision checks
need to know where the robot can actually be.  This is derived from the mesh alone, so
it works identically for generated scenes and user meshes:

* one downward ray per cell centre from robot height: the cell is *free* when the first
  surface hit is an upward-facing surface at floor level (z <= floor_tolerance), i.e.
  nothing occupies the robot's height band above it;
* a second, upward ray from just above the floor flags cells whose rays start inside a
  closed solid (the first face met is a back face), which would otherwise look free
  where a solid's bottom touches the floor;
* the free mask is eroded by the robot radius (distance transform) and the component
  containing start pose 0 is the *reachable* set.

Array convention: index [iy, ix]; cell (iy, ix) covers
x in [origin_x + ix*res, origin_x + (ix+1)*res) and likewise for y.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

if TYPE_CHECKING:
    from .model import Scene

FLOOR_TOLERANCE = 0.02


@dataclass
class GroundTruthGrid:
    """Free / occupied / reachable cells of a scene at one resolution (see module docstring)."""

    origin: np.ndarray
    resolution: float
    free: np.ndarray
    occupied: np.ndarray
    reachable: np.ndarray
    robot_free: np.ndarray
    clearance: np.ndarray
    robot_radius: float
    robot_height: float

    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape  # type: ignore[return-value]

    def reachable_area_m2(self) -> float:
        """Area of cells the robot centre can reach from start pose 0."""
        return float(self.reachable.sum()) * self.resolution**2

    def free_area_m2(self) -> float:
        """Area of cells whose robot-height band is empty and whose floor is visible."""
        return float(self.free.sum()) * self.resolution**2

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """(N,2) world x,y -> (N,2) int64 [iy, ix] (may lie outside the grid)."""
        xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        ij = np.floor((xy - self.origin) / self.resolution).astype(np.int64)
        return ij[:, ::-1].copy()

    def cell_to_world(self, ij: np.ndarray) -> np.ndarray:
        """(N,2) [iy, ix] -> (N,2) world x,y of the cell centres."""
        ij = np.atleast_2d(np.asarray(ij, dtype=np.float64))
        return self.origin + (ij[:, ::-1] + 0.5) * self.resolution

    def in_grid(self, ij: np.ndarray) -> np.ndarray:
        """Mask of [iy, ix] cells that lie inside the array."""
        ij = np.atleast_2d(ij)
        return (ij[:, 0] >= 0) & (ij[:, 0] < self.free.shape[0]) & (ij[:, 1] >= 0) & (ij[:, 1] < self.free.shape[1])

    def is_collision_free(self, xy: np.ndarray) -> np.ndarray:
        """Whether a robot centred at each (N,2) point is clear of geometry (eroded grid); off-grid -> False."""
        ij = self.world_to_cell(xy)
        inside = self.in_grid(ij)
        out = np.zeros(len(ij), dtype=bool)
        out[inside] = self.robot_free[ij[inside, 0], ij[inside, 1]]
        return out

    def is_reachable(self, xy: np.ndarray) -> np.ndarray:
        """Whether each (N,2) point lies in the reachable component."""
        ij = self.world_to_cell(xy)
        inside = self.in_grid(ij)
        out = np.zeros(len(ij), dtype=bool)
        out[inside] = self.reachable[ij[inside, 0], ij[inside, 1]]
        return out


def free_cells(
    scene: Scene, resolution: float = 0.05, robot_height: float = 1.1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ray-cast the (origin, free, occupied) masks of a scene; see module docstring."""
    import open3d as o3d

    if resolution <= 0 or robot_height <= FLOOR_TOLERANCE:
        raise ValueError("resolution must be > 0 and robot_height above the floor tolerance")
    lo, hi = scene.bounds()
    origin = np.floor(lo[:2] / resolution) * resolution
    width = int(np.ceil((hi[0] - origin[0]) / resolution))
    height = int(np.ceil((hi[1] - origin[1]) / resolution))
    ix, iy = np.meshgrid(np.arange(width), np.arange(height))
    cx = origin[0] + (ix.ravel() + 0.5) * resolution
    cy = origin[1] + (iy.ravel() + 0.5) * resolution
    n = cx.size
    rays = np.empty((2 * n, 6), dtype=np.float32)
    rays[:n, 0], rays[:n, 1], rays[:n, 2] = cx, cy, robot_height
    rays[:n, 3:] = (0.0, 0.0, -1.0)
    rays[n:, 0], rays[n:, 1], rays[n:, 2] = cx, cy, FLOOR_TOLERANCE
    rays[n:, 3:] = (0.0, 0.0, 1.0)
    hits = scene.raycasting_scene().cast_rays(o3d.core.Tensor(rays))
    t_hit = hits["t_hit"].numpy()
    prim = hits["primitive_ids"].numpy().astype(np.int64)
    valid = np.isfinite(t_hit)
    normal_z = np.zeros(2 * n, dtype=np.float32)
    normal_z[valid] = scene.triangle_normals()[prim[valid], 2]

    down_t, down_ok, down_nz = t_hit[:n], valid[:n], normal_z[:n]
    up_t, up_ok, up_nz = t_hit[n:], valid[n:], normal_z[n:]
    down_z = robot_height - np.where(down_ok, down_t, np.inf)
    floor_hit = down_ok & (down_z <= FLOOR_TOLERANCE) & (down_nz > 0.5)
    inside_solid = up_ok & (up_nz > 0.0)  # upward ray met a back face first
    band_hit = (down_ok & ((down_z > FLOOR_TOLERANCE) | (down_nz <= 0.0))) | inside_solid
    band_hit |= up_ok & (up_t < robot_height - FLOOR_TOLERANCE)
    free = (floor_hit & ~band_hit).reshape(height, width)
    occupied = band_hit.reshape(height, width)
    return origin, free, occupied


def robot_clearance(free: np.ndarray, resolution: float) -> np.ndarray:
    """Distance (m) from each free cell centre to the nearest non-free cell boundary (0 if not free)."""
    padded = np.pad(free, 1, constant_values=False)
    dist = ndimage.distance_transform_edt(padded)[1:-1, 1:-1]
    return np.maximum(dist - 0.5, 0.0) * resolution * free


def free_space_grid(
    scene: Scene, resolution: float = 0.05, robot_height: float = 1.1, robot_radius: float = 0.3
) -> GroundTruthGrid:
    """Compute the ground-truth grid of a scene (see module docstring); prefer `scene.ground_truth()`."""
    origin, free, occupied = free_cells(scene, resolution, robot_height)
    clearance = robot_clearance(free, resolution)
    robot_free = clearance >= robot_radius
    grid = GroundTruthGrid(origin=origin, resolution=float(resolution), free=free, occupied=occupied,
                           reachable=np.zeros_like(free), robot_free=robot_free, clearance=clearance,
                           robot_radius=float(robot_radius), robot_height=float(robot_height))
    grid.reachable = reachable_from(grid, scene.start_poses[:1, :2] if len(scene.start_poses) else None)
    return grid


def reachable_from(grid: GroundTruthGrid, start_xy: np.ndarray | None) -> np.ndarray:
    """Component of the eroded free space containing `start_xy` (largest component if None).

    A start point that falls on a non-free cell snaps to the nearest robot-free cell within
    two cells, so rounding of poses to the grid cannot empty the reachable set.
    """
    labels, count = ndimage.label(grid.robot_free)
    if count == 0:
        return np.zeros_like(grid.robot_free)
    if start_xy is None:
        sizes = np.bincount(labels.ravel())[1:]
        return labels == (int(np.argmax(sizes)) + 1)
    ij = grid.world_to_cell(np.asarray(start_xy, dtype=np.float64).reshape(1, 2))[0]
    h, w = labels.shape
    y0, y1 = max(ij[0] - 2, 0), min(ij[0] + 3, h)
    x0, x1 = max(ij[1] - 2, 0), min(ij[1] + 3, w)
    window = labels[y0:y1, x0:x1]
    if window.size == 0 or not np.any(window):
        return np.zeros_like(grid.robot_free)
    yy, xx = np.nonzero(window)
    d2 = (yy + y0 - ij[0]) ** 2 + (xx + x0 - ij[1]) ** 2
    k = int(np.argmin(d2))
    return labels == window[yy[k], xx[k]]


def select_start_poses(
    grid: GroundTruthGrid,
    count: int,
    rng: np.random.Generator,
    region: np.ndarray | None = None,
    spacing: float = 1.0,
) -> np.ndarray:
    """Pick `count` collision-free start poses (x, y, theta) clustered ~`spacing` apart.

    Mirrors robots that start together: the first pose is the cell furthest from obstacles
    in the largest robot-free component (optionally restricted to `region`, a bool mask of
    the grid), the others are greedily the nearest cells at least `spacing` from all chosen
    ones.  Falls back to smaller spacing / the whole component if the region is too small.
    Raises ValueError when no `count` poses fit at all.
    """
    component = reachable_from(grid, None)
    regions = [component & region] if region is not None else []
    regions.append(component)
    margin = grid.robot_radius + 0.1
    for area in regions:
        for gap in (spacing, 0.8 * spacing, 2.0 * grid.robot_radius + 0.1):
            cand = area & (grid.clearance >= margin)
            if not np.any(cand):
                continue
            iy, ix = np.nonzero(cand)
            xy = grid.cell_to_world(np.column_stack([iy, ix]))
            clear = grid.clearance[iy, ix]
            chosen = [int(np.argmax(clear))]
            dmin = np.linalg.norm(xy - xy[chosen[0]], axis=1)
            d_first = dmin.copy()
            while len(chosen) < count:
                score = np.where(dmin >= gap, d_first - 0.2 * clear, np.inf)
                k = int(np.argmin(score))
                if not np.isfinite(score[k]):
                    break
                chosen.append(k)
                dmin = np.minimum(dmin, np.linalg.norm(xy - xy[k], axis=1))
            if len(chosen) == count:
                theta = rng.uniform(-np.pi, np.pi, size=count)
                return np.column_stack([xy[chosen], theta])
    raise ValueError(f"cannot fit {count} robot start poses in the free space")
