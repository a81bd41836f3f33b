"""Soak: many robots at their normal scan rate for a long time; the center must keep up.

    .venv/bin/python benchmarks/bench_soak.py                       # both: 32 lockstep, 16 processes, 10 min
    .venv/bin/python benchmarks/bench_soak.py --mode distributed --agents 16 --sim-minutes 10 --time-scale 1

Prints, per soak: center queue depth max, dropped scans (gaps, lost tails, buffer drops, rejects), the
center's RSS after the warm-up (first simulated minute), half way and at the end (growth %), what the maps
held at the start and the end (``MissionCore.memory_mb``: the TSDF hash map, the object votes, the
occupancy grids), the RSS growth beyond the maps, and scans integrated per wall second. Bars (issue 6):
``--sim-minutes`` simulated minutes reached, zero dropped scans, every agent's link summary, RSS growth
< 20 % after the first minute (the TSDF is bounded by ``tsdf_resident_mb`` and pages the rest to disk) and
< 20 % beyond the maps (what else grows would be a leak), bounded queue depth. The default scene is
``xlarge`` so that 16 robots are still exploring after 10 simulated minutes.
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
    ap.add_argument("--size", default="xlarge", help="scene size class (small, medium, large, xlarge, fixture); "
                    "16 robots explore a large scene in ~7 simulated minutes, an xlarge one takes longer")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--full-cameras", action="store_true", help="the default 320x240+ cameras (heavier)")
    ap.add_argument("--out", default=None, help="distributed soak: keep its outputs here")
    ap.add_argument("--json", default=None, help="also write the figures to this file")
    ap.add_argument("--center-config", default=None,
                    help="distributed soak: center settings, e.g. configs/thorough-reconstruction.toml so that "
                         "16 robots still work at 10 simulated minutes")
    args = ap.parse_args()
    results = []
    sim_s = args.sim_minutes * 60.0
    if args.mode in ("lockstep", "both"):
        r = lockstep_soak(args.lockstep_robots, sim_s, args.size, args.seed, None if args.full_cameras else LIGHT_SIM)
        print("\n".join(r.lines()), flush=True)
        results.append(r)
    if args.mode in ("distributed", "both"):
        r = distributed_soak(args.agents, sim_s, args.size, args.seed, args.time_scale, not args.full_cameras,
                             Path(args.out) if args.out else None,
                             center_config=Path(args.center_config) if args.center_config else None)
        print("\n".join(r.lines()), flush=True)
        print(f"  details: {json.dumps({k: v for k, v in r.details.items() if k != 'rss_samples'})}")
        results.append(r)
    if args.json:
        Path(args.json).write_text(json.dumps([r.as_dict() for r in results], indent=2, default=str))
    ok = all(r.dropped == 0 and r.unaccounted_agents == 0 and r.sim_s >= sim_s - 1.0
             and r.rss_growth_pct < 20.0 and r.rss_beyond_maps_growth_pct < 20.0 for r in results)
    print("bars met" if ok else "bars NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
