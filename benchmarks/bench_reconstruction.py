"""Reconstruction quality: the same lockstep missions with and without reconstruction tasks.

    .venv/bin/python benchmarks/bench_reconstruction.py --size medium --seeds 0 1 2 [--assigner mdmtsp]
        [--config configs/thorough-reconstruction.toml]

Prints O-Comp / O-RMS (and T-C, D-C, explored share, wall time) per seed for ``ours`` and ``nore``
(exploration tasks only), then the mean difference — the bar is ``ours`` ≥ ``nore`` + 15 points of
O-Comp with O-RMS no worse. Also what a coarse grid of oracle cameras sees of the objects
(``sim_agents.evaluation.observable_share``, a lower bound of the observable share).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from asyncscan.config import load_toml
from sim_agents.evaluation import observable_share
from sim_agents.lockstep import LockstepConfig, run_lockstep
from sim_agents.scenes import generate_scene


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="medium")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--assigner", default="mdmtsp")
    ap.add_argument("--config", default=None, help="a TOML with [mission] / [reconstruction] tables, e.g. "
                    "configs/thorough-reconstruction.toml")
    args = ap.parse_args()
    cfg_file = load_toml(args.config, ("mission", "reconstruction"))
    recon = cfg_file.get("reconstruction", {})
    mission = {"assigner": args.assigner, **cfg_file.get("mission", {})}
    print(f"lockstep {args.size}, {args.robots} robots, assigner {args.assigner}; O-Comp tau = 5 cm")
    print(f"{'seed':>4} {'method':>6} {'term':>5} {'explored':>8} {'O-Comp %':>8} {'O-RMS m':>8} {'T-C min':>7} "
          f"{'D-C m':>6} {'T-LB':>5} {'recon tasks':>11} {'switches':>8} {'wall s':>6}")
    res: dict[str, list[dict]] = {"ours": [], "nore": []}
    oracle = []
    for seed in args.seeds:
        scene = generate_scene(args.size, seed)
        oracle.append(float(np.mean(list(observable_share(scene).values()))))
        print(f"{seed:>4} O-Comp of an oracle camera grid {oracle[-1]:.2f} %", flush=True)
        for method in ("ours", "nore"):
            t0 = time.perf_counter()
            cfg = LockstepConfig(robots=args.robots, seed=seed, method=method, mission=mission,
                                 reconstruction=recon)
            r = run_lockstep(scene, cfg, f"{method}{seed}", None, max_sim_s=3600)
            m = r.metrics
            res[method].append(m)
            recon = sum(len(s.tasks) for s in r.core.objects.states.values())
            switches = sum(x["mode_switches"] for x in m["robots"])
            print(f"{seed:>4} {method:>6} {str(m['terminated']):>5} {m['explored_fraction']:>8.4f} {m['o_comp']:>8.2f} "
                  f"{m['o_rms']:>8.4f} {m['t_c_min']:>7.2f} {m['d_c_m']:>6.1f} {m['t_lb']:>5.3f} {recon:>11} "
                  f"{switches:>8} {time.perf_counter() - t0:>6.1f}", flush=True)
    oc = {k: np.mean([m["o_comp"] for m in v]) for k, v in res.items()}
    orms = {k: np.mean([m["o_rms"] for m in v]) for k, v in res.items()}
    print(f"mean O-Comp: ours {oc['ours']:.2f} vs nore {oc['nore']:.2f} (+{oc['ours'] - oc['nore']:.2f} points); "
          f"mean O-RMS: ours {orms['ours']:.4f} vs nore {orms['nore']:.4f} m")
    print(f"mean O-Comp of the oracle camera grid {float(np.mean(oracle)):.2f} % (a lower bound of the observable)")


if __name__ == "__main__":
    main()
