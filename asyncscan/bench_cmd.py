"""``asyncscan bench``: the paper's experiments (Tables 1-3, fleet sweep, orderings, figures) in lockstep.

Runs a suite of ``sim_agents.experiments.suite`` over a process pool into ``--out`` (default
``out/bench/<date>/``), resuming what is already there, then writes the tables and figures.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from datetime import date
from pathlib import Path
from typing import Any

from .errors import UsageError


def add_bench_command(sub: Any, count: Any, seed: Any, positive_float: Any) -> None:
    """The ``bench`` subparser (``count``/``seed``/``positive_float`` are the CLI's argument types)."""
    from sim_agents.experiments.suite import ALL_METHODS, FIXTURE, SIZES, SUITES

    bench = sub.add_parser("bench", help="the paper's experiments: tables, orderings and figures")
    bench.add_argument("--suite", choices=tuple(SUITES), default=None,
                       help="; ".join(f"{s.name}: {s.description}" for s in SUITES.values())
                       + " (default: quick; with --report-only, the suite the folder's runs were made with)")
    bench.add_argument("--out", default=None, metavar="DIR",
                       help="output folder (default out/bench/<date>/); an existing one is resumed")
    bench.add_argument("--jobs", type=count, default=None, help="parallel runs (default: the CPU count)")
    bench.add_argument("--methods", nargs="+", choices=ALL_METHODS, default=None, metavar="METHOD",
                       help=f"only these methods (of {', '.join(ALL_METHODS)})")
    bench.add_argument("--sizes", nargs="+", choices=(*SIZES, FIXTURE), default=None, metavar="SIZE",
                       help="only these size classes (small, medium, large; fixture = the two-room test scene)")
    bench.add_argument("--seeds", nargs="+", type=seed, default=None, metavar="N", help="these seeds")
    bench.add_argument("--robots", nargs="+", type=count, default=None, metavar="N",
                       help="robot counts of the main matrix (the tables use the first)")
    bench.add_argument("--fleet-robots", nargs="+", type=count, default=None, metavar="N",
                       help="robot counts of the fleet sweep")
    bench.add_argument("--no-fleet", action="store_true", help="skip the fleet sweep")
    bench.add_argument("--max-sim-minutes", type=positive_float, default=None,
                       help="simulated time limit per run (default: the suite's)")
    bench.add_argument("--config", default=None, metavar="FILE.toml",
                       help="settings for every run, as for `asyncscan run --config` ([mission], [exploration], "
                            "[reconstruction], [agent], [sim] tables; e.g. configs/solid-bodies.toml); "
                            "runs with other settings in the same --out are kept apart")
    bench.add_argument("--no-progress", action="store_true", help="no progress bar")
    bench.add_argument("--report-only", action="store_true",
                       help="run nothing: rewrite the tables and figures from the runs already in --out (without "
                       "--suite: every run there of the settings in its suite.json)")
    bench.add_argument("--rescore", action="store_true",
                       help="run nothing: score the runs in --out again from their saved object clouds, against "
                       "this build's ground truth (and --tau), then rewrite the report as --report-only does; "
                       "runs saved without clouds keep their scores")
    bench.add_argument("--tau", type=positive_float, default=None, metavar="M",
                       help="with --rescore: O-Comp's distance threshold in metres (default 0.05, the paper's)")


def bench_command(args: argparse.Namespace) -> int:
    from sim_agents.experiments.report import write_bench_report
    from sim_agents.experiments.suite import (
        SUITE_FILE,
        SUITES,
        SuiteResult,
        available_methods,
        folder_suite,
        load_records,
        run_suite,
        suite_summary,
    )

    out = Path(args.out) if args.out else Path("out") / "bench" / date.today().isoformat()
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} is not a folder")
    if args.tau is not None and not args.rescore:
        raise UsageError("--tau is for --rescore (a run is scored at the paper's 0.05 m)")
    if args.rescore:
        if not out.is_dir():
            raise UsageError(f"--rescore: no folder {out}")
        args.report_only = True
    suite = SUITES[args.suite or "quick"]
    if args.report_only and args.suite is None:
        try:
            suite = folder_suite(out) or suite
        except ValueError as exc:
            raise UsageError(f"{exc} (pass --suite to report the folder with a named suite's matrix)") from None
    if args.config:
        suite = replace(suite, overrides=_with_config(suite, args.config))
    try:
        suite = suite.narrowed(methods=args.methods, sizes=args.sizes, seeds=args.seeds, robots=args.robots,
                               fleet_robots=() if args.no_fleet else args.fleet_robots,
                               max_sim_s=None if args.max_sim_minutes is None else 60.0 * args.max_sim_minutes)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    available = available_methods()
    if not any(m in available for m in suite.methods):
        raise UsageError("none of the methods " + ", ".join(suite.methods) + " is available in this build "
                         "(available: " + ", ".join(available) + ")")
    if args.report_only:
        keys = {s.key for s in suite.runs()}
        records = [r for r in load_records(out, suite.config_tag()) if r["key"] in keys]
        held = [] if records else load_records(out)  # read again only to word the error below
        if held:
            # the tables would be rewritten empty: the suite's matrix (by default --suite quick's) is not
            # what the folder's runs were made with
            raise UsageError(f"none of the {len(held)} runs in {out} is in suite {suite.name}'s matrix with these "
                             "settings: pass the --suite, --methods, --sizes, --seeds and --config they were run "
                             "with" + ("" if args.suite or (out / SUITE_FILE).exists()
                                      else f" (the folder has no {SUITE_FILE} to read them from)"))
        if args.rescore:
            from center.evaluation.objects import DEFAULT_TAU
            from sim_agents.experiments.rescore import rescore_records

            scored = rescore_records(out, records, DEFAULT_TAU if args.tau is None else args.tau)
            records = scored.records
            print(scored.summary())
        result = SuiteResult(out, suite, records, 0, len(records), (), 0.0)
    else:
        result = run_suite(suite, out, jobs=args.jobs, progress=not args.no_progress)
    written = write_bench_report(out, suite, result.records, available)
    for line in suite_summary(result):
        print(line)
    print(_headline(out))
    print(f"results in {out}/: " + ", ".join(sorted({p.name for p in written if p.parent == out}))
          + (f"; figures in {out}/figures/" if any(p.parent.name == "figures" for p in written) else ""))
    return 1 if result.failed else 0


def _merged(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``extra`` laid over it, table by table (nested tables merged, values replaced)."""
    out = dict(base)
    for key, value in extra.items():
        out[key] = _merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def _with_config(suite: Any, path: str) -> dict[str, Any]:
    """The suite's overrides with a config file's tables laid over them, checked before any run starts:
    a bad value is one line here, not a failed run per worker; a [mission] key that defines a method
    (``synchronous`` is NoFlow, ``mode_policy`` the NoSw/NoEx ablations) cannot be set for a suite."""
    from agent.params import AgentParams
    from center.core.methods import method_overrides
    from center.core.objects import reconstruction_params
    from center.core.params import REGION_FIELDS, MissionParams
    from center.core.planner import exploration_params
    from sim_agents.params import SimParams

    from .config import load_toml
    from .run_cmd import RUN_SECTIONS

    config = load_toml(path, RUN_SECTIONS)
    defined: set[str] = set(REGION_FIELDS)  # NBO x4's pre-split regions
    for method in suite.methods:
        try:
            defined |= set(method_overrides(method))
        except ValueError:
            pass  # run by the harness (NBO x4 is isolated missions of nbo1's definition)
    defining = sorted(defined & set(config.get("mission", {})))
    if defining:
        raise UsageError(f"{path}: [mission] {', '.join(defining)} define the methods; a suite cannot set them")
    merged = _merged(suite.overrides, config)
    try:
        mission = MissionParams.from_dict({"mission_id": "check", **merged.get("mission", {})})
        exploration_params(mission, merged.get("exploration", {}))
        reconstruction_params(mission, merged.get("reconstruction", {}))
        AgentParams.from_dict(merged.get("agent", {}))
        SimParams.from_dict(merged.get("sim", {}))
    except (ValueError, TypeError) as exc:
        raise UsageError(f"{path}: {exc}") from None
    return merged


def _headline(out: Path) -> str:
    """The orderings summary, one line."""
    import json

    path = out / "orderings.json"
    if not path.exists():
        return ""
    data = json.loads(path.read_text())
    counts: dict[str, int] = {}
    for item in data:
        counts[item["verdict"]] = counts.get(item["verdict"], 0) + 1
    return "orderings: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + " (see orderings.md)"
