"""Reconstruction quality: the same lockstep missions with and without reconstruction tasks.

    .venv/bin/python benchmarks/bench_reconstruction.py --size medium --seeds 0 1 2 [--assigner mdmtsp]
        [--config configs/thorough-reconstruction.toml ...] [--jobs 2] [--out out/bench/reconstruction.jsonl]

Runs, per seed and side by side, ``nore`` (exploration tasks only), ``ours`` with the default profile and
``ours`` with every ``--config`` profile given (a TOML with ``[mission]`` / ``[reconstruction]`` tables),
then prints O-Comp / O-RMS / T-C / D-C / T-LB per run and each profile's mean difference to ``nore`` —
the issue's bar is ``ours`` ≥ ``nore`` + 15 points of O-Comp with O-RMS no worse -- and, per object category,
the O-Comp each profile reaches against ``nore`` (objects paired by seed and instance; each run's line in
``--out`` holds its objects' scores and reconstruction-task counts). Also what a coarse grid of
oracle cameras sees of the objects (``sim_agents.evaluation.observable_share``, a lower bound of the
observable share). Every finished run is appended to ``--out`` as one JSON line; runs already there are
not run again (a stopped benchmark resumes).
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from asyncscan.config import load_toml

COLUMNS = (f"{'seed':>4} {'profile':>24} {'term':>5} {'explored':>8} {'O-Comp %':>8} {'O-RMS m':>8} {'T-C min':>7} "
           f"{'D-C m':>6} {'T-LB':>5} {'recon tasks':>11} {'given up':>8} {'wall s':>6}")


def run_one(size: str, seed: int, robots: int, method: str, mission: dict[str, Any],
            reconstruction: dict[str, Any]) -> dict[str, Any]:
    """One lockstep mission; the figures the table shows (runs in a worker process)."""
    from sim_agents.lockstep import LockstepConfig, run_lockstep
    from sim_agents.scenes import generate_scene

    t0 = time.perf_counter()
    cfg = LockstepConfig(robots=robots, seed=seed, method=method, mission=mission, reconstruction=reconstruction)
    r = run_lockstep(generate_scene(size, seed), cfg, f"{method}{seed}", None, max_sim_s=3600)
    m = r.metrics
    objects = r.core.objects
    # the scores are per ground-truth object; the task count is the map instance's of the same id, which is
    # that object with the ground-truth-id segmenter this benchmark runs
    per_object = [{**o, "recon_tasks": len(objects.states[o["instance"]].tasks) if o["instance"] in objects.states
                   else 0} for o in m.get("objects", [])]
    return {"terminated": m["terminated"], "explored": m["explored_fraction"], "o_comp": m["o_comp"],
            "o_rms": m["o_rms"], "t_c_min": m["t_c_min"], "d_c_m": m["d_c_m"], "t_lb": m["t_lb"],
            "recon_tasks": sum(len(s.tasks) for s in objects.states.values()),
            "given_up": sum(objects.history.no_more_tasks(i) for i in objects.states),
            "camera_in_solid_frames": m.get("camera_in_solid_frames", 0),
            "objects": per_object, "wall_s": time.perf_counter() - t0}


def oracle_share(size: str, seed: int) -> float:
    from sim_agents.evaluation import observable_share
    from sim_agents.scenes import generate_scene

    return float(np.mean(list(observable_share(generate_scene(size, seed)).values())))


def _row(r: dict[str, Any]) -> str:
    return (f"{r['seed']:>4} {r['profile']:>24} {str(r['terminated']):>5} {r['explored']:>8.4f} {r['o_comp']:>8.2f} "
            f"{r['o_rms']:>8.4f} {r['t_c_min']:>7.2f} {r['d_c_m']:>6.1f} {r['t_lb']:>5.3f} {r['recon_tasks']:>11} "
            f"{r['given_up']:>8} {r['wall_s']:>6.0f}")


def _by_category(name: str, base: list[dict[str, Any]], runs: list[dict[str, Any]]) -> str:
    """Mean O-Comp per object category against ``nore``, objects paired by (seed, instance): which
    kinds of furniture the reconstruction tasks complete and which they leave as exploration had them."""
    rows: dict[str, list[tuple[float, float, int]]] = {}
    for b, r in zip(base, runs, strict=True):
        before = {o["instance"]: o["o_comp"] for o in b.get("objects", [])}
        for o in r.get("objects", []):
            if o["instance"] in before:
                rows.setdefault(o["category"], []).append((before[o["instance"]], o["o_comp"], o["recon_tasks"]))
    if not rows:
        return f"{name}: no per-object figures in these runs"
    lines = [f"{name}, per category (objects; O-Comp nore -> {name}; reconstruction tasks per object):"]
    for cat, v in sorted(rows.items(), key=lambda kv: np.mean([a for a, _, _ in kv[1]])):
        a = np.array(v, dtype=float)
        lines.append(f"  {cat:>14} {len(a):>3}  {a[:, 0].mean():6.2f} -> {a[:, 1].mean():6.2f} "
                     f"({a[:, 1].mean() - a[:, 0].mean():+6.2f})  {a[:, 2].mean():5.1f}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="medium")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--assigner", default="mdmtsp")
    ap.add_argument("--config", action="append", default=[], help="a reconstruction profile to compare (TOML "
                    "with [mission] / [reconstruction] tables), e.g. configs/thorough-reconstruction.toml")
    ap.add_argument("--jobs", type=int, default=1, help="missions run at once (one process each)")
    ap.add_argument("--out", type=Path, default=Path("out/bench/reconstruction.jsonl"))
    ap.add_argument("--no-oracle", action="store_true", help="skip the oracle camera grid")
    args = ap.parse_args()

    profiles: dict[str, tuple[str, dict[str, Any], dict[str, Any]]] = {
        "nore": ("nore", {"assigner": args.assigner}, {}),
        "ours": ("ours", {"assigner": args.assigner}, {}),
    }
    for path in args.config:
        data = load_toml(path, ("mission", "reconstruction"))
        profiles[f"ours:{Path(path).stem}"] = ("ours", {"assigner": args.assigner, **data.get("mission", {})},
                                               data.get("reconstruction", {}))
    key = {"size": args.size, "robots": args.robots}
    done: dict[tuple[str, int], dict[str, Any]] = {}
    if args.out.is_file():
        for line in args.out.read_text().splitlines():
            r = json.loads(line)
            if all(r.get(k) == v for k, v in key.items()) and r["profile"] in profiles:
                done[(r["profile"], r["seed"])] = r
    args.out.parent.mkdir(parents=True, exist_ok=True)
    print(f"lockstep {args.size}, {args.robots} robots, assigner {args.assigner}; O-Comp tau = 5 cm; "
          f"{len(done)} runs already in {args.out}")
    print(COLUMNS)
    for r in sorted(done.values(), key=lambda r: (r["seed"], r["profile"])):
        print(_row(r), flush=True)
    todo = [(name, seed) for seed in args.seeds for name in profiles if (name, seed) not in done]
    with ProcessPoolExecutor(max(1, args.jobs)) as pool, args.out.open("a") as sink:
        futures = {pool.submit(run_one, args.size, seed, args.robots, *profiles[name]): (name, seed)
                   for name, seed in todo}
        oracle = {} if args.no_oracle else {seed: pool.submit(oracle_share, args.size, seed) for seed in args.seeds}
        for fut in as_completed(futures):
            name, seed = futures[fut]
            r = {**key, "profile": name, "seed": seed, "assigner": args.assigner, **fut.result()}
            done[(name, seed)] = r
            sink.write(json.dumps(r) + "\n")
            sink.flush()
            print(_row(r), flush=True)
        oracle_mean = float(np.mean([f.result() for f in oracle.values()])) if oracle else None
    base = [done[("nore", s)] for s in args.seeds]
    for name in profiles:
        if name == "nore":
            continue
        runs = [done[(name, s)] for s in args.seeds]
        d_comp = float(np.mean([a["o_comp"] - b["o_comp"] for a, b in zip(runs, base, strict=True)]))
        print(f"{name}: mean O-Comp {np.mean([r['o_comp'] for r in runs]):.2f} vs nore "
              f"{np.mean([r['o_comp'] for r in base]):.2f} ({d_comp:+.2f} points); mean O-RMS "
              f"{np.mean([r['o_rms'] for r in runs]):.4f} vs {np.mean([r['o_rms'] for r in base]):.4f} m; mean T-C "
              f"{np.mean([r['t_c_min'] for r in runs]):.2f} vs {np.mean([r['t_c_min'] for r in base]):.2f} min")
    for name in profiles:
        if name != "nore":
            print(_by_category(name, [done[("nore", s)] for s in args.seeds], [done[(name, s)] for s in args.seeds]))
    if oracle_mean is not None:
        print(f"mean O-Comp of the oracle camera grid {oracle_mean:.2f} % (a lower bound of the observable)")


if __name__ == "__main__":
    main()
