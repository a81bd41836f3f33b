"""Everything a suite writes from its run records: Tables 1-3, the fleet table, the orderings, where the robot
time went (``timeshare``), the figures.

``write_bench_report`` only reads ``runs.jsonl`` and ``runs/*.json.gz``, so it can be re-run on a folder
(e.g. after more methods landed and the suite resumed) without running anything.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import evidence, figures, stats, tables, timeshare
from .suite import METHOD_LABELS, Suite, available_methods, load_detail, suite_scene


def write_bench_report(out_dir: Path, suite: Suite, records: Sequence[dict[str, Any]],
                       available: Sequence[str] | None = None, draw: bool = True) -> list[Path]:
    """Write the tables (Markdown + CSV), ``timeshare``, ``orderings.md`` and the figures into ``out_dir``."""
    out_dir = Path(out_dir)
    available = tuple(available if available is not None else available_methods())
    robots = suite.main_robots
    sizes = suite.sizes
    written: list[Path] = []
    written += tables.table1(records, sizes, robots, available).write(out_dir, "table1")
    written += tables.table2(records, sizes, robots, available).write(out_dir, "table2")
    written += tables.table3(records, sizes, robots, available).write(out_dir, "table3")
    written += tables.runs_table(records).write(out_dir, "runs")
    ran = {r["method"] for r in records}
    order = [m for m in dict.fromkeys(tables.TABLE1 + tables.TABLE2 + tables.TABLE3) if m in ran]
    order += sorted(ran - set(order))
    shares = timeshare.timeshare_table(records, lambda r: load_detail(out_dir, r), order, sizes, robots)
    written += shares.write(out_dir, "timeshare")
    if suite.has_fleet:
        fleet_counts = sorted(set(suite.fleet_robots))
        written += tables.fleet_table(records, suite.fleet_methods, suite.fleet_size, fleet_counts,
                                      available, suite.fleet_seeds).write(out_dir, "fleet")
    reports = stats.evaluate(records, sizes, robots, available)
    by_group = evidence.groups(records, shares.csv_rows, robots)
    found = {rep.claim.id: evidence.explain(rep.claim.id, stats.failing_scopes(rep), by_group, robots)
             for rep in reports if rep.verdict != "yes"}
    written += stats.write_orderings(reports, out_dir, robots, found)
    if draw:
        written += _figures(out_dir, suite, records)
        written.append(figures.timeshare_plot(shares.csv_rows, out_dir / "figures" / "timeshare.png", robots))
        claims = [(rep.claim.text, rep.verdict, rep.claim.relation,
                   {r.scope: r.pairs for r in rep.results if r.scope != "all"}) for rep in reports]
        written.append(figures.orderings_plot(claims, out_dir / "figures" / "orderings.png"))
    return written


def _ok(records: Sequence[dict[str, Any]], method: str, size: str, seed: int, robots: int) -> dict[str, Any] | None:
    return next((r for r in records if r.get("status") == "ok" and r["method"] == method and r["size"] == size
                 and r["seed"] == seed and r["robots"] == robots), None)


def figure_size(suite: Suite) -> str:
    """The size class of the Gantt chart: medium when the suite has it (a scene like the paper's), else the first."""
    return "medium" if "medium" in suite.sizes else suite.sizes[0]


def _figures(out_dir: Path, suite: Suite, records: Sequence[dict[str, Any]]) -> list[Path]:
    fig_dir = out_dir / "figures"
    written: list[Path] = []
    robots, seed = suite.main_robots, suite.gantt_seed
    need = suite.start_poses_needed()
    size = figure_size(suite)
    panels = []
    for method in ("ours", "noflow"):
        rec = _ok(records, method, size, seed, robots)
        detail = load_detail(out_dir, rec) if rec else None
        if detail:
            panels.append((METHOD_LABELS[method], detail["events"]))
    if panels:
        written.append(figures.gantt_chart(
            panels, fig_dir / f"gantt_ours_noflow_{size}_s{seed}.png",
            title=f"Task scheduling, {robots} robots, scene {size} seed {seed} (like the paper's Figure 9)"))
    for size in suite.sizes:
        panels_p = []
        for method in tables.TABLE1 + tables.TABLE2[1:] + tuple(m for m in tables.TABLE3 if m != "ours"):
            rec = _ok(records, method, size, seed, robots)
            detail = load_detail(out_dir, rec) if rec else None
            if detail:
                panels_p.append((METHOD_LABELS[method], detail))
        if panels_p:
            scene = suite_scene(size, seed, need.get(size, 0))
            written.append(figures.path_plot(
                panels_p, scene, fig_dir / f"paths_{size}_s{seed}.png",
                title=f"Robot paths and tasks, {robots} robots, scene {scene.name} (like the paper's Figure 10)"))
    if suite.has_fleet:
        fs = suite.fleet_size
        fseed = suite.fleet_seeds[0]
        counts = sorted(set(suite.fleet_robots))
        series = {m: tables.fleet_series(records, m, fs, counts, seeds=suite.fleet_seeds) for m in suite.fleet_methods}
        written.append(figures.fleet_plot(series, fig_dir / "fleet_tc.png", fs,
                                          seeds=f"seed{'s' if len(suite.fleet_seeds) > 1 else ''} "
                                          + ", ".join(map(str, suite.fleet_seeds))))
        panels_f = []
        for n in counts:
            rec = _ok(records, "ours", fs, fseed, n)
            detail = load_detail(out_dir, rec) if rec else None
            if detail:
                panels_f.append((f"Ours, {n} robots", detail))
        if panels_f:
            scene = suite_scene(fs, fseed, need.get(fs, 0))
            written.append(figures.path_plot(
                panels_f, scene, fig_dir / f"paths_fleet_ours_{fs}_s{fseed}.png",
                title=f"Ours with growing fleets, scene {scene.name} (start poses: black circles, like Figure 11)"))
    return written
