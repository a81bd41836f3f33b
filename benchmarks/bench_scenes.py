"""Benchmark: scene generation and ground-truth grid time per size class.

Run: python benchmarks/bench_scenes.py [--seeds N]
Generation includes layout, furniture, mesh, the internal ground-truth check and
10k surface samples per object; the grid time is a fresh `free_space_grid` at 5 cm.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sim_agents.scenes import free_space_grid, generate_scene


def bench(size: str, seeds: int) -> dict[str, float]:
    """Mean/max generation and grid seconds plus area/object statistics for one size class."""
    gen, grid_t, areas, objects, tris = [], [], [], [], []
    for seed in range(seeds):
        t0 = time.perf_counter()
        scene = generate_scene(size, seed)
        gen.append(time.perf_counter() - t0)
        scene.raycasting_scene()
        t0 = time.perf_counter()
        free_space_grid(scene)
        grid_t.append(time.perf_counter() - t0)
        areas.append(scene.floor_area_m2())
        objects.append(len(scene.objects))
        tris.append(len(scene.triangles))
    return {"gen_mean_s": float(np.mean(gen)), "gen_max_s": float(np.max(gen)),
            "grid_mean_s": float(np.mean(grid_t)), "area_min": float(np.min(areas)),
            "area_max": float(np.max(areas)), "objects_mean": float(np.mean(objects)),
            "triangles_mean": float(np.mean(tris))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    generate_scene("small", 0)  # warm up imports / Embree
    print(f"{'size':8s} {'gen mean':>9s} {'gen max':>8s} {'grid':>7s} {'area m2':>13s} {'objects':>8s} {'tris':>8s}")
    for size in ("small", "medium", "large"):
        r = bench(size, args.seeds)
        print(f"{size:8s} {r['gen_mean_s']:8.3f}s {r['gen_max_s']:7.3f}s {r['grid_mean_s']:6.3f}s "
              f"{r['area_min']:6.0f}-{r['area_max']:<6.0f} {r['objects_mean']:8.1f} {r['triangles_mean']:8.0f}")


if __name__ == "__main__":
    main()
