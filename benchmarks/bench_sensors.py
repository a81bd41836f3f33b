"""Sensor throughput: frames/s for the head and hand cameras, lidar scans/s.

Run: ``python benchmarks/bench_sensors.py [--seconds 1.0] [--noise]``. Uses a generated "medium" scene
when ``sim_agents.scenes.generate_scene`` is importable, else a 6 x 4 m box room.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import numpy as np
import open3d as o3d

from sim_agents.params import HAND_CAMERA, HEAD_CAMERA, BodySpec, LidarSpec, NoiseSpec
from sim_agents.sensors import hand_camera_pose, head_camera_pose, render_depth, scan_lidar

_BOX_TRIS = np.array(
    [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
     [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]],
    dtype=np.uint32,
)


def _box(lo: tuple[float, ...], hi: tuple[float, ...]) -> np.ndarray:
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    return np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                     [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], dtype=np.float32)


def box_room() -> tuple[o3d.t.geometry.RaycastingScene, np.ndarray, tuple[float, float], str]:
    """6 x 4 x 2.5 m room with one box (instance 1) -> (rc, triangle_instance, centre xy, label)."""
    lx, ly, lz, t = 6.0, 4.0, 2.5, 0.1
    parts = [((-t, -t, -t), (lx + t, ly + t, 0.0), 0), ((-t, -t, lz), (lx + t, ly + t, lz + t), 0),
             ((-t, -t, 0.0), (0.0, ly + t, lz), 0), ((lx, -t, 0.0), (lx + t, ly + t, lz), 0),
             ((0.0, -t, 0.0), (lx, 0.0, lz), 0), ((0.0, ly, 0.0), (lx, ly + t, lz), 0),
             ((4.0, 1.7, 0.0), (4.6, 2.3, 0.8), 1)]
    verts = [_box(lo, hi) for lo, hi, _ in parts]
    tris = [_BOX_TRIS + np.uint32(8 * i) for i in range(len(parts))]
    inst = np.concatenate([np.full(12, iid, np.int32) for _, _, iid in parts])
    rc = o3d.t.geometry.RaycastingScene()
    rc.add_triangles(o3d.core.Tensor(np.concatenate(verts)), o3d.core.Tensor(np.concatenate(tris)))
    return rc, inst, (2.0, 2.0), "box room (84 triangles)"


def load_scene() -> tuple[o3d.t.geometry.RaycastingScene, np.ndarray, tuple[float, float], str]:
    try:
        from sim_agents.scenes import generate_scene  # type: ignore[attr-defined]
    except ImportError:
        return box_room()
    try:
        scene = generate_scene("medium", 0)
    except Exception as exc:  # noqa: BLE001 - a colleague's module; fall back rather than fail the bench
        print(f"generate_scene failed ({exc!r}); using the box room")
        return box_room()
    poses = np.asarray(getattr(scene, "start_poses", np.zeros((0, 3))))
    if len(poses):
        xy = (float(poses[0, 0]), float(poses[0, 1]))
    else:
        lo, hi = scene.bounds()
        xy = (float(lo[0] + hi[0]) / 2, float(lo[1] + hi[1]) / 2)
    label = f"generated medium scene ({len(scene.triangles)} triangles)"
    return scene.raycasting_scene(), scene.triangle_instance, xy, label


def rate(fn: Callable[[int], object], seconds: float) -> float:
    """Calls per second of ``fn(i)`` over at least ``seconds`` (after one warm-up call)."""
    fn(0)
    n, t0 = 0, time.perf_counter()
    while (dt := time.perf_counter() - t0) < seconds:
        fn(n)
        n += 1
    return n / dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--noise", action="store_true", help="also time renders with depth noise")
    args = ap.parse_args()
    rc, inst, (x, y), label = load_scene()
    body, lidar = BodySpec(), LidarSpec()
    rng = np.random.default_rng(0)
    print(f"scene: {label}; open3d {o3d.__version__}")

    def head(spec, noise=None):
        return lambda i: render_depth(rc, inst, spec, head_camera_pose(x, y, 0.1 * i, -0.3, body), rng, noise)

    def hand(spec, noise=None):
        return lambda i: render_depth(rc, inst, spec, hand_camera_pose(x, y, 1.0, 0.1 * i, -0.5), rng, noise)

    cases: list[tuple[str, Callable[[int], object]]] = [
        ("head camera 320x240", head(HEAD_CAMERA)),
        ("head camera 640x480", head(HEAD_CAMERA.scaled(640, 480))),
        ("hand camera 320x240", hand(HAND_CAMERA)),
        ("hand camera 160x120", hand(HAND_CAMERA.scaled(160, 120))),
    ]
    if args.noise:
        cases += [
            ("head camera 320x240 + noise", head(HEAD_CAMERA, NoiseSpec())),
            ("hand camera 320x240 + noise", hand(HAND_CAMERA, NoiseSpec())),
        ]
    cases.append((f"lidar {lidar.num_beams} beams", lambda i: scan_lidar(rc, lidar, x, y, 0.01 * i, rng)))
    for name, fn in cases:
        r = rate(fn, args.seconds)
        unit = "scans/s" if name.startswith("lidar") else "frames/s"
        print(f"{name:32s} {r:10.1f} {unit}  ({1000.0 / r:.2f} ms)" if math.isfinite(r) else name)


if __name__ == "__main__":
    main()
