"""TSDF integration frames/s at 160x120, 320x240, 640x480 and ObjectMap ms/frame, on a medium scene; and
growing the block map by 25 %: Open3D's ``reserve`` against ``TSDFMap._grow``, side by side.

Run: ``.venv/bin/python benchmarks/bench_tsdf.py [--frames N] [--seed S] [--grow-blocks N ...]``. Frames are
rendered first (not timed) from reachable poses x yaws of a generated medium apartment, then integrated in
order. The growth is timed on maps of N random blocks with random values; both results are checked equal.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import open3d.core as o3c

from center.mapping import (
    FrameView,
    GeometricSegmenter,
    GroundTruthSegmenter,
    ObjectMap,
    TSDFMap,
    TSDFParams,
    backproject,
)
from sim_agents.params import HEAD_CAMERA, BodySpec
from sim_agents.scenes import generate_scene
from sim_agents.sensors import head_camera_pose, render_depth


def _poses(scene, n: int) -> list[np.ndarray]:
    grid = scene.ground_truth()
    lo, hi = scene.bounds()
    xy = np.array([(x, y) for x in np.arange(lo[0] + 0.5, hi[0], 1.5) for y in np.arange(lo[1] + 0.5, hi[1], 1.5)])
    xy = xy[grid.is_reachable(xy)]
    out = [head_camera_pose(x, y, th, tilt, BodySpec()) for x, y in xy
           for th in np.arange(4) * math.pi / 2 for tilt in (-0.4, 0.0)]
    return out[:: max(1, len(out) // n)][:n]


def _filled(n: int, rng: np.random.Generator) -> TSDFMap:
    tsdf = TSDFMap(TSDFParams(block_count=n))
    h = tsdf._grid.hashmap()
    codes = rng.choice(400**3, n, replace=False)
    keys = np.stack([codes % 400, codes // 400 % 400, codes // 160_000], axis=1).astype(np.int32) - 200
    h.insert(o3c.Tensor(keys), [o3c.Tensor(rng.random((n, 8, 8, 8, 1), dtype=np.float32)) for _ in range(2)])
    return tsdf


def _grow(n: int) -> None:
    """Grow a full map of ``n`` blocks by 25 %, both ways, and check both hold the same blocks and values."""
    rng = np.random.default_rng(n)
    a, b = _filled(n, rng), _filled(n, np.random.default_rng(n))
    t0 = time.perf_counter()
    a._grid.hashmap().reserve(int(n * 1.25))
    t1 = time.perf_counter()
    b._grow(int(n * 1.25))
    t2 = time.perf_counter()
    keys = o3c.Tensor(b._resident()[1])
    (sa, _), (sb, _) = a._grid.hashmap().find(keys), b._grid.hashmap().find(keys)
    same = all(np.array_equal(x.numpy()[sa.numpy()], y.numpy()[sb.numpy()])
               for x, y in zip(a._grid.hashmap().value_tensors(), b._grid.hashmap().value_tensors(), strict=True))
    print(f"grow {n} blocks by 25 %: Open3D reserve {t1 - t0:5.2f} s, TSDFMap._grow {t2 - t1:5.2f} s "
          f"({(t1 - t0) / max(t2 - t1, 1e-9):4.1f}x), same blocks and values: {same}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--grow-blocks", type=int, nargs="*", default=[20_000, 40_000, 80_000])
    args = ap.parse_args()
    for n in args.grow_blocks:
        _grow(n)
    scene = generate_scene("medium", args.seed)
    rc = scene.raycasting_scene()
    poses = _poses(scene, args.frames)
    for w, h in ((160, 120), (320, 240), (640, 480)):
        spec = HEAD_CAMERA.scaled(w, h)
        renders = [render_depth(rc, scene.triangle_instance, spec, t) for t in poses]
        tsdf = TSDFMap()
        t0 = time.perf_counter()
        for r in renders:
            tsdf.integrate(r.depth_m, spec.intrinsics(), r.world_from_camera, 5.0)
        dt = time.perf_counter() - t0
        tsdf_l = TSDFMap(TSDFParams())
        t1 = time.perf_counter()
        for r in renders:
            tsdf_l.integrate(r.depth_m, spec.intrinsics(), r.world_from_camera, 5.0, labels=r.instance)
        dl = time.perf_counter() - t1
        print(f"TSDF {w}x{h}: {len(renders) / dt:6.1f} frames/s ({1000 * dt / len(renders):5.1f} ms/frame), "
              f"with labels {len(renders) / dl:6.1f} frames/s; blocks {tsdf.block_count}")
        if (w, h) == (320, 240):
            for name, seg in (("ground-truth", GroundTruthSegmenter()), ("geometric", GeometricSegmenter())):
                om, t_seg, t_int = ObjectMap(), 0.0, 0.0
                for r in renders:
                    pts = backproject(r.depth_m, spec.intrinsics(), r.world_from_camera, 2)
                    view = FrameView(camera_position=r.world_from_camera[:3, 3], instance=r.instance[::2, ::2])
                    a = time.perf_counter()
                    s = seg.segment(pts, view)
                    b = time.perf_counter()
                    om.integrate(view, pts, s)
                    t_int += time.perf_counter() - b
                    t_seg += b - a
                n = len(renders)
                print(f"ObjectMap 320x240 stride 2, {name}: integrate {1000 * t_int / n:5.1f} ms/frame, "
                      f"segment {1000 * t_seg / n:5.1f} ms/frame, {len(om.objects())} objects")


if __name__ == "__main__":
    main()
