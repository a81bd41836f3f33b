"""Soak: many robots at their normal scan rate for a long time; the center must keep up.

    .venv/bin/python benchmarks/bench_soak.py                       # both: 32 lockstep, 16 processes, 10 min
    .venv/bin/python benchmarks/bench_soak.py --mode distributed --agents 16 --sim-minutes 10 --time-scale 1

Prints, per soak: center queue depth max, dropped scans (gaps, lost tails, buffer drops, rejects), the
center's RSS after the warm-up (first simulated minute), half way and at the end (growth %), and scans
integrated per wall second. Bars (issue 6): zero dropped scans, center RSS growth < 20 % over the second
half (the maps grow while the scene is being discovered; what grows after that would be a leak), bounded
queue depth. A mission that ends before ``--sim-minutes`` ends the soak (the line says so).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim_agents.soak import LIGHT_SIM, distributed_soak, lockstep_soak  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=("lockstep", "distributed", "both"), default="both")
    ap.add_argument("--lockstep-robots", type=int, default=32)
    ap.add_argument("--agents", type=int, default=16, help="agent processes of the distributed soak")
    ap.add_argument("--sim-minutes", type=float, default=10.0)
    ap.add_argument("--time-scale", type=float, default=1.0, help="distributed soak: simulated s per wall s")
    ap.add_argument("--size", default="large", help="scene size class (small, medium, large, fixture)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--full-cameras", action="store_true", help="the default 320x240+ cameras (heavier)")
    ap.add_argument("--out", default=None, help="distributed soak: keep its outputs here")
    ap.add_argument("--json", default=None, help="also write the figures to this file")
    args = ap.parse_args()
    results = []
    sim_s = args.sim_minutes * 60.0
    if args.mode in ("lockstep", "both"):
        r = lockstep_soak(args.lockstep_robots, sim_s, args.size, args.seed, None if args.full_cameras else LIGHT_SIM)
        print("\n".join(r.lines()), flush=True)
        results.append(r)
    if args.mode in ("distributed", "both"):
        r = distributed_soak(args.agents, sim_s, args.size, args.seed, args.time_scale, not args.full_cameras,
                             Path(args.out) if args.out else None)
        print("\n".join(r.lines()), flush=True)
        print(f"  details: {json.dumps({k: v for k, v in r.details.items() if k != 'rss_samples'})}")
        results.append(r)
    if args.json:
        Path(args.json).write_text(json.dumps([r.as_dict() for r in results], indent=2, default=str))
    ok = all(r.dropped == 0 and r.rss_second_half_growth_pct < 20.0 for r in results)
    print("bars met" if ok else "bars NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
