"""Lockstep missions on generated apartments: speed (sim s per wall s), planning latency, outcome.

    .venv/bin/python benchmarks/bench_mission.py --size medium --seeds 0 1 2 [--robots 4] [--repeat-first]

Prints one row per seed and a summary; ``--repeat-first`` runs the first seed twice and checks that the
metrics are identical (determinism by seed).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from sim_agents.lockstep import LockstepConfig, run_lockstep
from sim_agents.scenes import generate_scene


def _strip(m: dict) -> dict:
    m = json.loads(json.dumps(m))
    for k in ("wall_s", "mission_id"):
        m.pop(k, None)
    for k in ("latency_ms_median", "latency_ms_p95", "latency_ms_max"):
        m["planning"].pop(k, None)
    return m


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="medium")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--method", default="ours")
    ap.add_argument("--repeat-first", action="store_true")
    args = ap.parse_args()
    print(f"lockstep {args.size} missions, {args.robots} robots, method {args.method}")
    print(f"{'seed':>4} {'area m2':>8} {'term':>5} {'explored':>9} {'T-C min':>8} {'D-C m':>7} {'D-LB':>6} "
          f"{'T-LB':>6} {'rounds':>6} {'plan med ms':>11} {'plan p95 ms':>11} {'wall s':>7} {'sim/wall':>8}")
    latencies: list[float] = []
    rows = []
    for seed in args.seeds:
        scene = generate_scene(args.size, seed)
        t0 = time.perf_counter()
        r = run_lockstep(scene, LockstepConfig(robots=args.robots, seed=seed, method=args.method),
                         f"bench{seed}", None, max_sim_s=3600)
        wall = time.perf_counter() - t0
        m = r.metrics
        latencies += r.core.planning.latencies_ms
        rows.append(m)
        print(f"{seed:>4} {scene.floor_area_m2():>8.1f} {str(m['terminated']):>5} {m['explored_fraction']:>9.4f} "
              f"{m['t_c_min']:>8.2f} {m['d_c_m']:>7.1f} {m['d_lb']:>6.3f} {m['t_lb']:>6.3f} "
              f"{m['planning']['rounds']:>6} {m['planning']['latency_ms_median']:>11.1f} "
              f"{m['planning']['latency_ms_p95']:>11.1f} {wall:>7.1f} {60 * m['t_c_min'] / wall:>8.2f}", flush=True)
        if args.repeat_first and seed == args.seeds[0]:
            again = run_lockstep(scene, LockstepConfig(robots=args.robots, seed=seed, method=args.method),
                                 f"bench{seed}", None, max_sim_s=3600)
            same = _strip(again.metrics) == _strip(m)
            print(f"     seed {seed} repeated: metrics identical = {same}", flush=True)
    lat = np.asarray(latencies)
    print(f"all {len(rows)} terminated: {all(m['terminated'] for m in rows)}; "
          f"explored min {min(m['explored_fraction'] for m in rows):.4f}; "
          f"planning latency over {lat.size} rounds: median {np.median(lat):.1f} ms, p95 {np.percentile(lat, 95):.1f} ms")


if __name__ == "__main__":
    main()
