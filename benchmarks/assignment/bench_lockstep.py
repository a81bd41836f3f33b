"""Lockstep missions per assigner: mission figures and planning-round latency.

    python benchmarks/assignment/bench_lockstep.py --size medium --seeds 0 1 2 --assigners nearest mdmtsp

Like ``benchmarks/bench_mission.py`` but with the assigner as a mission parameter, so nearest and the
MDMTSP assigner are compared on the same scenes and seeds. Latency is per planning round (the whole
round: snapshot, task generation, cost matrix, assignment, routes); the machine is shared, so compare
the mission figures (T-C, D-C, D-LB, T-LB) first and the timings second.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sim_agents.lockstep import LockstepConfig, run_lockstep
from sim_agents.scenes import generate_scene


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="medium")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--assigners", nargs="+", default=["nearest", "mdmtsp"])
    args = ap.parse_args()
    print("| assigner | seed | term | T-C min | D-C m | D-LB | T-LB | rounds | plan med / p95 / max ms | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in args.assigners:
        for seed in args.seeds:
            scene = generate_scene(args.size, seed)
            t0 = time.perf_counter()
            r = run_lockstep(scene, LockstepConfig(robots=args.robots, seed=seed, mission={"assigner": name}),
                             f"bench-{name}-{seed}", None, max_sim_s=3600)
            m, pl = r.metrics, r.metrics["planning"]
            lat = np.asarray(r.core.planning.latencies_ms)
            print(f"| {name} | {seed} | {m['terminated']} | {m['t_c_min']:.2f} | {m['d_c_m']:.1f} | {m['d_lb']:.3f} | "
                  f"{m['t_lb']:.3f} | {pl['rounds']} | {np.median(lat):.0f} / {np.percentile(lat, 95):.0f} / "
                  f"{lat.max():.0f} | {time.perf_counter() - t0:.0f} |", flush=True)


if __name__ == "__main__":
    main()
