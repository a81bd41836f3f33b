"""Ground truth the center is scored against: the floor area a robot can reach and see."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from center.core.evaluation import GroundTruthArea

from .scenes import Scene


def reachable_free_area(scene: Scene, resolution: float = 0.05, robot_radius: float = 0.3,
                        robot_height: float = 1.1) -> GroundTruthArea:
    """Free cells within a robot radius of a reachable robot-centre cell.

    The reachable set of the ground-truth grid holds robot *centres*; the floor the robot can explore
    extends one radius around them (up to walls and furniture), so the centres are dilated by the
    radius and clipped to the free cells.
    """
    gt = scene.ground_truth(resolution=resolution, robot_height=robot_height, robot_radius=robot_radius)
    r = int(np.ceil(robot_radius / resolution))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    disc = xx**2 + yy**2 <= r * r
    mask = ndimage.binary_dilation(gt.reachable, structure=disc) & gt.free
    objects = {int(i): np.asarray(p, dtype=np.float64) for i, p in scene.gt_samples.items()}
    categories = {int(o.instance_id): o.category for o in scene.objects}
    return GroundTruthArea(mask, (float(gt.origin[0]), float(gt.origin[1])), float(resolution), objects, categories)


def observable_share(scene: Scene, tau: float = 0.05, heights: tuple[float, ...] = (0.35, 0.7, 1.05, 1.4),
                     spacing: float = 0.3, max_range: float = 3.0, samples: int = 1000, reach: float = 2.5,
                     robot_radius: float = 0.3, arm_reach: float = 1.0, seed: int = 0) -> dict[int, float]:
    """What a coarse grid of oracle cameras sees of each object, counted like O-Comp (share in %, within
    ``tau`` of a visible sample): a *lower bound* of how much of an object any robot could observe.

    Oracle cameras stand on a ``spacing`` grid of free space within ``arm_reach`` of the reachable floor
    (the arm holds the hand camera over furniture too) and within ``reach`` of the object, at each of
    ``heights``, and see a sample when the ray to it meets nothing first and it is within ``max_range``.
    Faces resting on the floor, against walls or inside other objects are never seen. Robots that scan
    from many more poses than this grid (the thorough reconstruction profile) score above it, so it is
    no ceiling; it shows how much of a scene is plainly in view.
    """
    import open3d as o3d
    from scipy.spatial import cKDTree

    area = reachable_free_area(scene, robot_radius=robot_radius)
    cells = area.cell_centres()
    if len(cells) == 0:
        return {int(i): 0.0 for i in scene.gt_samples}
    lo, hi = cells.min(axis=0) - arm_reach, cells.max(axis=0) + arm_reach
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0], spacing), np.arange(lo[1], hi[1], spacing))
    grid = np.column_stack([gx.ravel(), gy.ravel()])
    grid = grid[cKDTree(cells).query(grid, k=1)[0] <= arm_reach]
    rc = scene.raycasting_scene()
    all_cams = np.concatenate([np.column_stack([grid, np.full(len(grid), h)]) for h in heights]).astype(np.float32)
    pts = o3d.core.Tensor(all_cams)
    free = (rc.compute_occupancy(pts).numpy() < 0.5) & (rc.compute_distance(pts).numpy() > 0.05)
    all_cams = all_cams[free]
    rng = np.random.default_rng(seed)
    out: dict[int, float] = {}
    for inst, full in sorted(scene.gt_samples.items()):
        full = np.asarray(full, dtype=np.float32).reshape(-1, 3)
        if len(full) == 0:
            out[int(inst)] = 0.0
            continue
        q = full[rng.choice(len(full), min(samples, len(full)), replace=False)]
        lo, hi = q.min(axis=0), q.max(axis=0)
        cams = all_cams[np.all((all_cams[:, :2] > lo[:2] - reach) & (all_cams[:, :2] < hi[:2] + reach), axis=1)]
        seen = np.zeros(len(q), dtype=bool)
        for c0 in range(0, len(cams), 200):
            c = cams[c0 : c0 + 200]
            d = q[None] - c[:, None]
            dist = np.linalg.norm(d, axis=2)
            rays = np.concatenate([np.broadcast_to(c[:, None], d.shape), d / np.maximum(dist, 1e-9)[..., None]], axis=2)
            t = rc.cast_rays(o3d.core.Tensor(rays.reshape(-1, 6).astype(np.float32)))["t_hit"].numpy()
            t = t.reshape(dist.shape)
            seen |= ((t >= dist - 0.01) & (dist <= max_range)).any(axis=0)
        covered = cKDTree(q[seen]).query(full, k=1)[0] <= tau if seen.any() else np.zeros(len(full), dtype=bool)
        out[int(inst)] = float(100.0 * covered.mean())
    return out
