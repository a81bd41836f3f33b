"""Faults in the middle of lockstep missions: what they cost in T-C, and that nothing is lost or done twice.

    .venv/bin/python benchmarks/bench_resilience.py --size small --seeds 0 1 2 [--light]

Scenarios, all of one scene and seed with 4 robots, times taken from the unharmed run's T-C:
kill agent r1 at 30 % and at 60 %; cut r1 off the network from 40 % for 20 %; stop the center at 50 %
for 10 % and resume it from its store. Each prints T-C and its penalty over the unharmed run, whether it
ended by itself, tasks done, tasks done twice (must be 0), tasks released by lost robots, tasks left
unfinished on a path (must be 0), scans missing at the center, scans dropped by agents' buffers, and for
the restart the stored scan count before and after the replay.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim_agents import faults  # noqa: E402
from sim_agents.lockstep import LockstepConfig, build_lockstep  # noqa: E402
from sim_agents.soak import LIGHT_SIM  # noqa: E402

VICTIM = "r1"


def run(scene: Any, cfg: LockstepConfig, kind: str, at_s: float = 0.0, for_s: float = 0.0,
        max_sim_s: float = 3600.0) -> dict[str, Any]:
    cut = kind == "cut"
    world = build_lockstep(scene, cfg, "res", max_sim_s=max_sim_s,
                           agent_transport=faults.cuttable_agents({VICTIM}) if cut else None)
    events: list[dict[str, Any]] = []
    world.core.events.listeners.append(events.append)
    store_dir = Path(tempfile.mkdtemp(prefix="asyncscan-res-"))
    if kind == "restart":
        faults.record_center(world, store_dir)
    out: dict[str, Any] = {"scenario": kind, "at_s": round(at_s, 1), "for_s": round(for_s, 1)}
    t0 = time.perf_counter()
    fired = healed = False
    while not world.core.done and world.t < max_sim_s:
        started = world.core.started_at or 0.0
        if not fired and kind != "none" and world.t - started >= at_s:
            fired = True
            if kind == "kill":
                faults.kill_agent(world, VICTIM)
            elif cut:
                faults.node_of(world, VICTIM).transport.cut()
            elif kind == "restart":
                out["stored_before"] = faults.stop_center(world)
                faults.step_agents_only(world, max(1, round(for_s / world.dt)))
                report = faults.resume_center(world, store_dir)
                out.update(replayed=report.scans, replay_s=round(report.replay_s, 2))
                healed = True
        if cut and fired and not healed and world.t - started >= at_s + for_s:
            faults.node_of(world, VICTIM).transport.heal()
            healed = True
        world.step()
    core = world.core
    finished = [e["task"] for e in events if e["type"] in ("task_done", "task_failed")]
    out.update(
        terminated=core.state.value == "finished", t_c_min=round(core.mission_time_s() / 60.0, 3),
        wall_s=round(time.perf_counter() - t0, 1), tasks_done=len(finished),
        tasks_twice=len(finished) - len(set(finished)),
        tasks_released=sum(e.get("tasks_released", 0) for e in events if e["type"] == "robot_lost"),
        tasks_unfinished=sum(r.remaining for r in core.robots.values() if not r.lost),
        scans=core.counters.scans, scans_missing=sum(r.scans.missing for r in core.robots.values()),
        scans_lost_tail=sum(max(0, n.core.last_scan_seq - core.robots[n.robot_id].scans.highest) for n in world.nodes),
        buffer_dropped=sum(n.buffer.dropped for n in world.nodes),
        buffered=sum(n.link.buffered for n in world.nodes), flushed=sum(n.link.flushed for n in world.nodes),
        duplicates=core.counters.duplicates, lost=sorted(r.id for r in core.robots.values() if r.lost),
    )
    if kind == "restart" and world.service.recorder is not None:
        out["stored_after"] = world.service.recorder.store.scan_count()
    world.close()
    return out


def table(scene_name: str, size: str, seed: int, robots: int, light: bool, rows: list[dict[str, Any]]) -> bool:
    print(f"\nscene {scene_name} ({size}, seed {seed}), {robots} robots, "
          f"{'160x120' if light else 'default'} cameras; unharmed T-C {rows[0]['t_c_min']:.2f} min\n")
    print("| scenario | T-C min | penalty | ended | tasks done | done twice | released | unfinished | "
          "scans missing | buffer dropped | buffered→flushed | stored before→replayed→after |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    ok = True
    for r in rows:
        print(f"| {_name(r)} | {r['t_c_min']:.2f} | {_penalty(r, rows[0]):+.0f} % | {'yes' if r['terminated'] else 'NO'} | "
              f"{r['tasks_done']} | {r['tasks_twice']} | {r['tasks_released']} | {r['tasks_unfinished']} | "
              f"{r['scans_missing'] + r['scans_lost_tail']} | {r['buffer_dropped']} | {r['buffered']}→{r['flushed']} "
              f"| {_store(r)} |")
        ok &= r["terminated"] and r["tasks_twice"] == 0 and r["tasks_unfinished"] == 0
        if r["scenario"] != "kill":
            ok &= r["scans_missing"] + r["scans_lost_tail"] + r["buffer_dropped"] == 0
        if "stored_before" in r:
            ok &= r["replayed"] == r["stored_before"]
    return ok


def _name(r: dict[str, Any]) -> str:
    return {"none": "unharmed", "kill": f"kill {VICTIM} at {r['at_s']:.0f} s",
            "cut": f"cut {VICTIM} {r['at_s']:.0f}–{r['at_s'] + r['for_s']:.0f} s",
            "restart": f"center down {r['at_s']:.0f}–{r['at_s'] + r['for_s']:.0f} s"}[r["scenario"]]


def _penalty(r: dict[str, Any], ref: dict[str, Any]) -> float:
    return 100.0 * (r["t_c_min"] - ref["t_c_min"]) / ref["t_c_min"]


def _store(r: dict[str, Any]) -> str:
    if "stored_before" not in r:
        return "—"
    return f"{r['stored_before']}→{r['replayed']}→{r['stored_after']} ({r['replay_s']} s)"


SCENARIOS = (("kill", 0.3, 0.0, "kill at 30 %"), ("kill", 0.6, 0.0, "kill at 60 %"),
             ("cut", 0.4, 0.2, "cut 40–60 %"), ("restart", 0.5, 0.1, "center down 50–60 %"))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="small")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--light", action="store_true", help="160x120 cameras (faster)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    from sim_agents.experiments.suite import suite_scene

    ok, every = True, []
    for seed in args.seeds:
        scene = suite_scene(args.size, seed, args.robots)
        cfg = LockstepConfig(robots=args.robots, seed=seed, sim=LIGHT_SIM if args.light else {})
        rows = [run(scene, cfg, "none")]
        ref = rows[0]["t_c_min"] * 60.0
        print(json.dumps(rows[0]), flush=True)
        for kind, at, length, _ in SCENARIOS:
            rows.append(run(scene, cfg, kind, at * ref, length * ref))
            print(json.dumps(rows[-1]), flush=True)
        ok &= table(scene.name, args.size, seed, args.robots, args.light, rows)
        every.append(rows)
    if len(every) > 1:
        print(f"\nT-C penalty over the unharmed run, {len(every)} seeds (mean, min..max):")
        for i, (_, _, _, label) in enumerate(SCENARIOS, start=1):
            pens = [_penalty(rows[i], rows[0]) for rows in every]
            print(f"  {label}: {sum(pens) / len(pens):+.0f} % ({min(pens):+.0f}..{max(pens):+.0f} %)")
    if args.json:
        Path(args.json).write_text(json.dumps(every, indent=2))
    print("\nbars met" if ok else "\nbars NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
