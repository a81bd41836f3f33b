"""Where a mission's robot time goes: seconds per agent phase, mode and task kind, for one lockstep run.

    .venv/bin/python benchmarks/bench_phases.py --method ours --size small --seed 4

Runs one mission with the quick suite's half-size depth images and, at every lockstep step, books each
agent's step to (phase, mode, kind of the task it holds): driving as an explorer or as a reconstructor,
head sweeps, hand-camera frames, mode switches, waiting. Why: T-C differences between methods come from
how much of the fleet's time goes to work of each kind (e.g. Ours' reconstruction against Dong's
synchronous waits), which the per-run totals (busy / idle) do not show.
"""

from __future__ import annotations

import argparse
import collections
import sys

QUICK_CAMERAS = {"head_camera": {"width": 160, "height": 120}, "hand_camera": {"width": 128, "height": 96}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--method", default="ours")
    ap.add_argument("--size", default="small")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--max-sim-minutes", type=float, default=30.0)
    args = ap.parse_args(argv)

    from sim_agents.experiments.suite import suite_scene
    from sim_agents.lockstep import LockstepConfig, build_lockstep

    scene = suite_scene(args.size, args.seed, args.robots)
    cfg = LockstepConfig(robots=args.robots, seed=args.seed, method=args.method, sim=QUICK_CAMERAS)
    world = build_lockstep(scene, cfg, f"{args.method}-{args.size}-{args.seed}", max_sim_s=args.max_sim_minutes * 60)
    booked: collections.Counter[tuple[str, str, str]] = collections.Counter()
    try:
        while not world.core.done and world.t < args.max_sim_minutes * 60:
            world.step()
            for node in world.nodes:
                agent = node.core
                task = agent.current_task()
                booked[(agent.phase.value, str(agent.mode), task.kind.value if task else "-")] += world.dt
    finally:
        world.close()
    total = sum(booked.values())
    print(f"{args.method} on {args.size} seed {args.seed}, {args.robots} robots: T-C {world.t / 60:.2f} min, "
          f"{total:.0f} robot-s")
    print(f"{'phase':10s} {'mode':14s} {'task':15s} {'robot-s':>8s} {'share':>6s}")
    for (phase, mode, kind), sec in sorted(booked.items(), key=lambda kv: -kv[1]):
        print(f"{phase:10s} {mode:14s} {kind:15s} {sec:8.1f} {100 * sec / total:5.1f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
