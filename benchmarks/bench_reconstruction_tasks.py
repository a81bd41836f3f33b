"""Timing of reconstruction task generation (paper 4.2) per object of a generated scene.

A medium scene from the generator; each object's partial cloud = its ground-truth
samples visible (Open3D ray casting) from one viewpoint (two for every other object);
the occupancy grid and planning grid come from the scene's ground-truth free space.
The stand-in completer returns the object's ground-truth cloud; its own time (a dict
lookup) is reported separately from the generation time.
Target: <= 100 ms per object.  Run: ``python benchmarks/bench_reconstruction_tasks.py``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from center.generation import (
    ObjectObservation,
    ReconstructionParams,
    estimate_normals,
    generate_reconstruction_tasks,
)
from center.mapping import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from center.planning import PlanningGrid
from sim_agents.scenes import Scene, generate_scene


def occupancy_from_scene(scene: Scene, res: float = 0.05) -> OccupancyGrid:
    """Occupancy grid with the scene's ground-truth free / occupied cells."""
    gt = scene.ground_truth(resolution=res)
    lo, hi = scene.bounds()
    g = OccupancyGrid(
        resolution=res,
        extent_m=float(max(hi[0] - lo[0], hi[1] - lo[1]) + 4.0),
        center_xy=(float(lo[0] + hi[0]) / 2, float(lo[1] + hi[1]) / 2),
    )
    h, w = g.shape
    yy, xx = np.mgrid[0:h, 0:w]
    ij = gt.world_to_cell(g.cell_to_world(yy, xx).reshape(-1, 2))
    ok = gt.in_grid(ij)
    iy = np.clip(ij[:, 0], 0, gt.shape[0] - 1)
    ix = np.clip(ij[:, 1], 0, gt.shape[1] - 1)
    st = np.full(ij.shape[0], UNKNOWN, dtype=np.int8)
    st[ok & gt.free[iy, ix]] = FREE
    st[ok & gt.occupied[iy, ix]] = OCCUPIED
    g.set_states(st.reshape(h, w))
    return g


def visible_from(scene: Scene, pts: np.ndarray, eye: np.ndarray) -> np.ndarray:
    import open3d as o3d

    d = pts - eye
    dist = np.linalg.norm(d, axis=1)
    rays = np.hstack([np.broadcast_to(eye, pts.shape), d / dist[:, None]]).astype(np.float32)
    hit = scene.raycasting_scene().cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
    return hit >= dist - 0.02


def partial_cloud(scene: Scene, inst: int, n_views: int) -> np.ndarray:
    """Samples of ``inst`` visible from the first ``n_views`` collision-free eyes around it."""
    obj = scene.object(inst)
    pts = np.asarray(scene.gt_samples[inst], dtype=np.float64)
    r = float(np.linalg.norm(obj.size[:2])) / 2 + 1.0
    ang = np.arange(8) * (np.pi / 4)
    eyes_xy = obj.center[:2] + r * np.column_stack([np.cos(ang), np.sin(ang)])
    free = scene.ground_truth().is_collision_free(eyes_xy)
    cand = eyes_xy[free]
    order = np.concatenate([np.arange(0, len(cand), 3), np.setdiff1d(np.arange(len(cand)), np.arange(0, len(cand), 3))])
    keep = np.zeros(pts.shape[0], dtype=bool)
    used = 0
    for xy in cand[order]:  # spread-out eyes first; skip eyes that see nothing (behind a wall)
        seen = visible_from(scene, pts, np.array([xy[0], xy[1], 1.2]))
        if seen.sum() >= 50:
            keep |= seen
            used += 1
            if used == n_views:
                break
    return pts[keep]


class TimedGTCompleter:
    """Returns the ground-truth cloud of the object nearest to the input; times itself."""

    def __init__(self, scene: Scene) -> None:
        self.clouds = {i: np.asarray(c, dtype=np.float64) for i, c in scene.gt_samples.items()}
        self.centres = {i: c.mean(axis=0) for i, c in self.clouds.items()}
        self.seconds = 0.0

    def complete(self, points: np.ndarray) -> np.ndarray:
        t = time.perf_counter()
        c = points.mean(axis=0)
        inst = min(self.centres, key=lambda i: float(np.linalg.norm(self.centres[i] - c)))
        out = self.clouds[inst]
        self.seconds += time.perf_counter() - t
        return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", default="medium")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    t0 = time.perf_counter()
    scene = generate_scene(args.size, seed=args.seed)
    occ = occupancy_from_scene(scene)
    pg = PlanningGrid.from_occupancy(occ, robot_radius=0.3, coarse_resolution=0.1)
    print(f"scene {args.size}/{args.seed}: {len(scene.objects)} objects, setup {time.perf_counter() - t0:.1f} s")
    params = ReconstructionParams()
    completer = TimedGTCompleter(scene)
    rows = []
    for k, obj in enumerate(scene.objects):
        pts = partial_cloud(scene, obj.instance_id, 1 + k % 2)
        # normals as the map gives them (one per point), so the test against the observed surface runs too;
        # PCA normals oriented away from the cloud's centroid stand in for the map's camera-facing ones
        # (an object no viewpoint of the partial cloud sees has no points: scored as "too_few_points")
        normals = estimate_normals(pts, 16) if len(pts) >= 3 else None
        obs = ObjectObservation(obj.instance_id, obj.category, pts, normals)
        best = np.inf
        comp = 0.0
        for _ in range(args.repeat):
            completer.seconds = 0.0
            t = time.perf_counter()
            res = generate_reconstruction_tasks([obs], completer, pg, params, occupancy=occ)
            dt = time.perf_counter() - t
            if dt < best:
                best, comp = dt, completer.seconds
        a = res.objects[0]
        rows.append(best - comp)
        print(
            f"  id {obj.instance_id:3d} {obj.category:10s} pts {pts.shape[0]:6d} score {a.mean_score:5.3f} "
            f"{a.reason:15s} tasks {a.n_tasks}  gen {1000 * (best - comp):6.1f} ms  completer {1000 * comp:5.2f} ms"
        )
    r = np.array(rows)
    print(
        f"generation per object (excl. completer): median {1000 * np.median(r):.1f} ms, "
        f"max {1000 * r.max():.1f} ms, mean {1000 * r.mean():.1f} ms (target <= 100 ms)"
    )


if __name__ == "__main__":
    main()
