"""Side-by-side A/B of one mission setting: the same method, scenes and seeds with and without it.

    .venv/bin/python benchmarks/bench_setting_ab.py --method ours --size small --seeds 0 1 2 \\
        --set mission.recon_transit=false

Runs every (variant, seed) in lockstep (two at a time by default) with the quick suite's half-size depth
images, and prints T-C, O-Comp, T-LB and explored share per run and the means per variant; every run's
record (events, trails, tasks, as the suite keeps them) goes under ``--out``. ``--set`` takes
``section.field=value`` (value parsed as JSON, else a string; ``sim.body.robot_contacts=true`` reaches a
table inside a section); several ``--set`` make one variant.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

QUICK_CAMERAS: dict[str, Any] = {"sim": {"head_camera": {"width": 160, "height": 120},
                                         "hand_camera": {"width": 128, "height": 96}}}


def parse_setting(text: str) -> tuple[str, str, Any]:
    """``section.field=value`` -> (section, field, value)."""
    key, sep, raw = text.partition("=")
    section, dot, name = key.partition(".")
    if not sep or not dot or not section or not name:
        raise argparse.ArgumentTypeError(f"expected section.field=value, got {text!r}")
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return section, name, value


def _run(job: tuple[str, dict[str, Any], str, str, int, int, float, str]) -> dict[str, Any]:
    """One mission through the suite's runner, so that its record (events, trails, tasks) is kept."""
    label, overrides, method, size, seed, robots, max_s, runs_dir = job
    from sim_agents.experiments.suite import RunSpec, execute_run

    record = execute_run(RunSpec(method, size, seed, robots), overrides, max_s, runs_dir, robots, label)
    if record["status"] != "ok":
        raise RuntimeError(f"{label} seed {seed}: {record['error']}")
    m = record["metrics"]
    return {"variant": label, "seed": seed, "t_c_min": m["t_c_min"], "o_comp": m["o_comp"],
            "t_lb": m["t_lb"], "explored": m["explored_fraction"], "terminated": m["terminated"],
            "record": str(Path(runs_dir) / record["detail"])}


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_.=" else "_" for c in text)[:80]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--method", default="ours")
    ap.add_argument("--size", default="small")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--set", dest="settings", type=parse_setting, action="append", required=True,
                    help="section.field=value for the B variant (repeatable)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--max-sim-minutes", type=float, default=30.0)
    ap.add_argument("--out", type=Path, default=Path("out/bench/ab"),
                    help="each run's record goes to OUT/<variant>/<run>.json.gz (as the suite's runs/)")
    ap.add_argument("--only-b", action="store_true", help="run only the B variant (A's figures are known)")
    args = ap.parse_args(argv)
    variant_b = copy.deepcopy(QUICK_CAMERAS)
    for section, name, value in args.settings:
        *inner, leaf = name.split(".")  # sim.body.robot_contacts: a table inside the section
        table = variant_b.setdefault(section, {})
        for key in inner:
            table = table.setdefault(key, {})
        table[leaf] = value
    label_b = ", ".join(f"{s}.{n}={json.dumps(v)}" for s, n, v in args.settings)
    variants = {label_b: variant_b} if args.only_b else {"default": QUICK_CAMERAS, label_b: variant_b}
    jobs = [(label, ov, args.method, args.size, seed, args.robots, args.max_sim_minutes * 60.0,
             str(args.out / _slug(label))) for label, ov in variants.items() for seed in args.seeds]
    with ProcessPoolExecutor(max(1, args.jobs)) as pool:
        rows = list(pool.map(_run, jobs))
    print(f"{args.method} on {args.size} seeds {args.seeds}, {args.robots} robots")
    print(f"{'variant':40s} {'seed':>4s} {'T-C min':>8s} {'O-Comp %':>9s} {'T-LB':>6s} {'explored':>8s} ended")
    for r in rows:
        print(f"{r['variant']:40s} {r['seed']:4d} {r['t_c_min']:8.2f} {r['o_comp']:9.1f} {r['t_lb']:6.3f} "
              f"{r['explored']:8.4f} {r['terminated']}  {r['record']}")
    for label in variants:
        mine = [r for r in rows if r["variant"] == label]
        print(f"{label:40s} mean T-C {np.mean([r['t_c_min'] for r in mine]):.2f} min, "
              f"O-Comp {np.mean([r['o_comp'] for r in mine]):.1f} %, T-LB {np.mean([r['t_lb'] for r in mine]):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
