"""`solve` sub-commands for the `asyncscan` CLI: `solve tsp` and `solve mdmtsp` on benchmark files.

Mounted by the top-level CLI like the scene commands::

    sub = parser.add_subparsers(dest="command")
    add_solve_commands(sub)
    ...
    if args.command == "solve":
        return run_solve_command(args)

Output: one JSON line on stdout. ``solve tsp FILE.tsp`` -> ``{"cost", "tour"}`` (0-based nodes in file
order, TSPLIB EUC_2D units); ``solve mdmtsp FILE.dat`` -> ``{"cost", "tours"}`` (one closed tour per
depot, starting with the depot's index, depots 0..D-1 then customers D..D+n-1, closing edge implied;
cost = sum of round(100 · euclidean) per edge). Exit codes: 0 ok, 2 bad arguments / unreadable file
(one line on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from .instances import InstanceFormatError, mdmtsp_tours_cost, read_barreto_dat, read_tsplib, tsp_tour_cost
from .mdmtsp_standard import StandardMDMTSPParams, solve_standard_mdmtsp
from .tsp import TSPParams, solve_tsp

__all__ = ["add_solve_commands", "run_solve_command"]

EXIT_OK = 0
EXIT_BAD_INPUT = 2


def add_solve_commands(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register `solve tsp` and `solve mdmtsp` on an argparse sub-parsers object."""
    solve = subparsers.add_parser("solve", help="solve a TSPLIB or Barreto MDMTSP benchmark file")
    sub = solve.add_subparsers(dest="solve_command", metavar="{tsp,mdmtsp}")
    for name, helptext, default in (
        ("tsp", "closed tour of a TSPLIB EUC_2D .tsp file", 1.0),
        ("mdmtsp", "multi-depot multiple TSP of a Barreto .dat file", 1.0),
    ):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("file", help="instance file")
        p.add_argument("--time-limit", type=float, default=default, help=f"seconds (default {default})")
        p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    return solve


def run_solve_command(args: argparse.Namespace) -> int:
    """Execute a parsed `solve ...` command; returns the process exit code."""
    command = getattr(args, "solve_command", None)
    try:
        limit = float(getattr(args, "time_limit", 1.0))
        if not np.isfinite(limit) or limit <= 0:
            raise ValueError(f"--time-limit must be a positive number of seconds, got {limit}")
        seed = int(getattr(args, "seed", 0))
        if seed < 0:
            raise ValueError(f"--seed must be >= 0, got {seed}")
        rng = np.random.default_rng(seed)
        if command == "tsp":
            inst = read_tsplib(args.file)
            res = solve_tsp(inst.cost, params=TSPParams(time_limit_s=limit, max_kicks=10**9), rng=rng)
            out = {"cost": tsp_tour_cost(inst.cost, res.order), "tour": [int(v) for v in res.order]}
        elif command == "mdmtsp":
            inst = read_barreto_dat(args.file)
            sol = solve_standard_mdmtsp(inst.cost, inst.n_depots, StandardMDMTSPParams(time_limit_s=limit), rng)
            tours = [[dep, *route] for dep, route in enumerate(sol.routes)]
            out = {"cost": mdmtsp_tours_cost(inst.cost, tours), "tours": tours}
        else:
            raise ValueError("choose a solve command: tsp or mdmtsp")
    except (InstanceFormatError, ValueError) as exc:
        print(f"asyncscan solve: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(json.dumps(out))
    return EXIT_OK
