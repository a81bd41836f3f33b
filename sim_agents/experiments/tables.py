"""The paper's Tables 1-3 and the fleet table: mean ± std over seeds (n runs), as Markdown and CSV.

Input is the suite's run records (``runs.jsonl``: method, size, seed, robots, status, metrics). A method
that this build does not have, that the suite did not run, or whose runs all failed gets a row that says
so instead of numbers. Standard deviations are sample standard deviations (ddof = 1); with one run there
is none ("–").
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .suite import METHOD_LABELS


@dataclass(frozen=True)
class Metric:
    key: str
    """The ``metrics.json`` key (SI units; the CSV keeps them)."""
    label: str
    scale: float = 1.0
    """Markdown shows ``value * scale`` (O-RMS in cm)."""
    digits: int = 1
    better: str = "lower"


METRICS: tuple[Metric, ...] = (
    Metric("o_comp", "O-Comp (%)", 1.0, 1, "higher"),
    Metric("o_rms", "O-RMS (cm)", 100.0, 2),
    Metric("t_c_min", "T-C (min)", 1.0, 1),
    Metric("d_c_m", "D-C (m)", 1.0, 1),
    Metric("d_lb", "D-LB", 1.0, 3),
    Metric("t_lb", "T-LB", 1.0, 3),
)
METRIC_BY_KEY = {m.key: m for m in METRICS}
NOT_AVAILABLE = "not available in this build"
NOT_RUN = "not run in this suite"


@dataclass
class Summary:
    """Mean, std and count of each metric over a group of runs, or why there are none."""

    status: str
    """'ok' or a reason (NOT_AVAILABLE, NOT_RUN, 'failed (k runs)')."""
    n: int = 0
    failed: int = 0
    terminated: int = 0
    mean: dict[str, float] = field(default_factory=dict)
    std: dict[str, float] = field(default_factory=dict)
    values: dict[str, list[float]] = field(default_factory=dict)


def summarise(records: Iterable[dict[str, Any]], method: str, sizes: Sequence[str], robots: int,
              available: Iterable[str], metrics: Sequence[Metric] = METRICS,
              seeds: Sequence[int] | None = None, scenes: Collection[tuple[str, int]] | None = None) -> Summary:
    """The runs of ``method`` on ``sizes`` with ``robots`` robots (all their seeds, or ``seeds``; only the
    (size class, seed) pairs in ``scenes`` when given)."""
    group = [r for r in records if r["method"] == method and r["size"] in sizes and r["robots"] == robots
             and (seeds is None or r["seed"] in seeds) and (scenes is None or (r["size"], r["seed"]) in scenes)]
    ok = [r for r in group if r.get("status") == "ok"]
    failed = len(group) - len(ok)
    if not group:
        return Summary(NOT_AVAILABLE if method not in set(available) else NOT_RUN)
    if not ok:
        return Summary(f"failed ({failed} run{'s' if failed != 1 else ''})", failed=failed)
    out = Summary("ok", n=len(ok), failed=failed, terminated=sum(bool(r["metrics"].get("terminated")) for r in ok))
    for m in metrics:
        vals = [float(v) for r in ok if (v := r["metrics"].get(m.key)) is not None and math.isfinite(float(v))]
        out.values[m.key] = vals
        out.mean[m.key] = float(np.mean(vals)) if vals else math.nan
        out.std[m.key] = float(np.std(vals, ddof=1)) if len(vals) > 1 else math.nan
    return out


def fmt(mean: float, std: float, metric: Metric) -> str:
    """'12.3 ± 0.4' in the metric's display unit; '–' for a missing std."""
    if not math.isfinite(mean):
        return "–"
    d = metric.digits
    text = f"{mean * metric.scale:.{d}f}"
    return text + (f" ± {std * metric.scale:.{d}f}" if math.isfinite(std) else " ± –")


@dataclass
class Table:
    """One table: Markdown rows for people, CSV rows (raw SI values) for scripts."""

    title: str
    header: list[str]
    rows: list[list[str]] = field(default_factory=list)
    csv_rows: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def markdown(self) -> str:
        lines = [f"# {self.title}", ""]
        lines += ["| " + " | ".join(self.header) + " |", "|" + "|".join("---" for _ in self.header) + "|"]
        lines += ["| " + " | ".join(row) + " |" for row in self.rows]
        if self.notes:
            lines += [""] + [f"{n}" for n in self.notes]
        return "\n".join(lines) + "\n"

    def csv(self) -> str:
        buf = io.StringIO()
        fields: list[str] = []
        for row in self.csv_rows:
            fields += [k for k in row if k not in fields]
        writer = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
        writer.writeheader()
        for row in self.csv_rows:
            writer.writerow({k: _csv_value(v) for k, v in row.items()})
        return buf.getvalue()

    def write(self, out_dir: Path, stem: str) -> list[Path]:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        md, cs = out_dir / f"{stem}.md", out_dir / f"{stem}.csv"
        md.write_text(self.markdown(), encoding="utf-8")
        cs.write_text(self.csv(), encoding="utf-8")
        return [md, cs]


def _csv_value(v: Any) -> Any:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return v


def _label(method: str) -> str:
    return METHOD_LABELS.get(method, method)


def _add_row(table: Table, lead: list[str], csv_lead: dict[str, Any], method: str, s: Summary,
             metrics: Sequence[Metric] = METRICS, extra: Sequence[tuple[str, str, Any]] = ()) -> None:
    """``extra``: (markdown cell, csv key, csv value) appended after the metrics."""
    if s.status != "ok":
        table.rows.append([*lead, _label(method), *([s.status] + ["" for _ in metrics[1:]]), "0", "",
                           *("" for _ in extra)])
        table.csv_rows.append({**csv_lead, "method": method, "label": _label(method), "status": s.status, "n": 0})
        return
    cells = [fmt(s.mean[m.key], s.std[m.key], m) for m in metrics]
    ended = f"{s.terminated}/{s.n}" + (f", {s.failed} failed" if s.failed else "")
    table.rows.append([*lead, _label(method), *cells, str(s.n), ended, *(e[0] for e in extra)])
    row: dict[str, Any] = {**csv_lead, "method": method, "label": _label(method), "status": "ok", "n": s.n,
                           "terminated": s.terminated, "failed": s.failed}
    for m in metrics:
        row[f"{m.key}_mean"] = s.mean[m.key]
        row[f"{m.key}_std"] = s.std[m.key]
    for _, key, value in extra:
        row[key] = value
    table.csv_rows.append(row)


def method_table(records: Sequence[dict[str, Any]], title: str, methods: Sequence[str], sizes: Sequence[str],
                 robots: int, available: Iterable[str], pooled: bool = False) -> Table:
    """Rows per size class x method (and, with ``pooled``, first the size classes pooled: Table 3)."""
    available = tuple(available)
    header = ["Scenes", "Method", *(m.label for m in METRICS), "n", "ended"]
    table = Table(title, header)
    common = common_scenes(records, methods, sizes, robots) if pooled and len(sizes) > 1 else None
    if common:  # none in common: no pooled rows (the note says so), not a row of "not run" for each method
        for method in methods:
            s = summarise(records, method, sizes, robots, available, scenes=common)
            _add_row(table, ["all"], {"scenes": "all", "robots": robots}, method, s)
    for size in sizes:
        for method in methods:
            s = summarise(records, method, (size,), robots, available)
            _add_row(table, [size], {"scenes": size, "robots": robots}, method, s)
    table.notes = _notes(robots, records, sizes)
    if common is not None:
        table.notes.append(_common_note(common, sizes))
    return table


def common_scenes(records: Sequence[dict[str, Any]], methods: Sequence[str], sizes: Sequence[str],
                  robots: int) -> set[tuple[str, int]]:
    """The (size class, seed) scenes on which every method of ``methods`` that ran at all ended a run.

    Why: the pooled rows of Table 3 set methods side by side, and a method's mean over other scenes than
    another's says little of the two: a slow method run on small scenes only can read faster than one run on
    every class (BENCHMARKS.md, session 38: NoFlow read 10 % slower than Ours pooled over what each ran, 52 %
    on NoFlow's own scenes).
    """
    sets = [{(r["size"], r["seed"]) for r in records if r["method"] == m and r["size"] in sizes
             and r["robots"] == robots and r.get("status") == "ok"} for m in methods]
    sets = [s for s in sets if s]
    return set.intersection(*sets) if sets else set()


def _common_note(common: set[tuple[str, int]], sizes: Sequence[str]) -> str:
    if not common:
        return "all: no scene on which every method here ended a run, so no pooled rows."
    parts = []
    for size in sizes:
        seeds = sorted(seed for s, seed in common if s == size)
        if seeds:
            parts.append(f"{size} {_seed_ranges(seeds)}")
    return (f"all = the size classes pooled over the {len(common)} scenes every method here ended a run on "
            f"({'; '.join(parts)}), so that its rows compare like with like; the rows by size class average "
            "every run of each method.")


def _seed_ranges(seeds: Sequence[int]) -> str:
    """[0, 1, 2, 5] -> '0-2, 5'."""
    out: list[str] = []
    start = prev = seeds[0]
    for s in (*seeds[1:], None):
        if s is not None and s == prev + 1:
            prev = s
            continue
        out.append(f"{start}" if start == prev else f"{start}-{prev}")
        if s is not None:
            start = prev = s
    return ", ".join(out)


def _notes(robots: int, records: Sequence[dict[str, Any]], sizes: Sequence[str]) -> list[str]:
    seeds = sorted({r["seed"] for r in records if r["size"] in sizes and r["robots"] == robots})
    return [f"{robots} robots; mean ± std (sample, ddof = 1) over the seeds {seeds or '–'} "
            "(each seed is one generated scene and the mission seed); n = runs averaged; "
            "ended = runs that terminated by themselves / n. O-RMS in cm here, metres in the CSV."]


TABLE1 = ("ours", "dong")
TABLE2 = ("ours", "nbo1", "nbo4")
TABLE3 = ("nosw-3e1r", "nosw-2e2r", "nosw-1e3r", "nore", "noex", "noflow", "ours")
FLEET_METRICS = tuple(METRIC_BY_KEY[k] for k in ("t_c_min", "d_c_m", "t_lb", "d_lb", "o_comp"))


def table1(records: Sequence[dict[str, Any]], sizes: Sequence[str], robots: int, available: Iterable[str]) -> Table:
    return method_table(records, "Table 1 — Ours vs Dong 2019, by size class", TABLE1, sizes, robots, available)


def table2(records: Sequence[dict[str, Any]], sizes: Sequence[str], robots: int, available: Iterable[str]) -> Table:
    return method_table(records, "Table 2 — Ours vs NBO×1 and NBO×4 (Liu et al. 2018), by size class", TABLE2,
                        sizes, robots, available)


def table3(records: Sequence[dict[str, Any]], sizes: Sequence[str], robots: int, available: Iterable[str]) -> Table:
    return method_table(records, "Table 3 — ablations (all size classes pooled, then by size class)", TABLE3,
                        sizes, robots, available, pooled=True)


def fleet_table(records: Sequence[dict[str, Any]], methods: Sequence[str], size: str, robot_counts: Sequence[int],
                available: Iterable[str], seeds: Sequence[int] | None = None) -> Table:
    """T-C etc. per robot count and method, with Ours' T-C gain over each other method (from the means).

    ``seeds``: the fleet sweep's seeds (so every robot count averages the same scenes)."""
    available = tuple(available)
    others = [m for m in methods if m != "ours"]
    header = ["Robots", "Method", *(m.label for m in FLEET_METRICS), "n", "ended", "Ours' T-C gain"]
    table = Table(f"Fleet size — {', '.join(_label(m) for m in methods)} on {size} scenes", header)
    for robots in robot_counts:
        sums = {m: summarise(records, m, (size,), robots, available, FLEET_METRICS, seeds) for m in methods}
        ours = sums.get("ours")
        for method in methods:
            s = sums[method]
            gain_md, gain = "", math.nan
            if method in others and ours is not None and ours.status == "ok" and s.status == "ok":
                gain = 1.0 - ours.mean["t_c_min"] / s.mean["t_c_min"] if s.mean["t_c_min"] > 0 else math.nan
                gain_md = f"{100 * gain:+.0f} %" if math.isfinite(gain) else "–"
            _add_row(table, [str(robots)], {"size": size, "robots": robots}, method, s, FLEET_METRICS,
                     extra=[(gain_md, "ours_t_c_gain", gain)])
    table.notes = [f"mean ± std over the seeds {list(seeds) if seeds is not None else 'all'}; Ours' T-C gain = 1 − T-C(Ours) / T-C(method), from the means "
                   "(positive: Ours is faster)."]
    return table


def fleet_series(records: Sequence[dict[str, Any]], method: str, size: str, robot_counts: Sequence[int],
                 metric: str = "t_c_min", seeds: Sequence[int] | None = None
                 ) -> tuple[list[int], list[float], list[float]]:
    """(robot counts, means, stds) of ``metric`` for the fleet plot (counts without a run left out)."""
    xs, ms, ss = [], [], []
    for robots in robot_counts:
        vals = [float(r["metrics"][metric]) for r in records if r.get("status") == "ok" and r["method"] == method
                and r["size"] == size and r["robots"] == robots and r["metrics"].get(metric) is not None
                and (seeds is None or r["seed"] in seeds)]
        if vals:
            xs.append(robots)
            ms.append(float(np.mean(vals)))
            ss.append(float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0)
    return xs, ms, ss


def runs_table(records: Sequence[dict[str, Any]]) -> Table:
    """Every run, one row each (runs.md / runs.csv): the raw material of the other tables."""
    table = Table("Every run", ["Run", "Status", *(m.label for m in METRICS), "explored", "ended", "wall (s)"])
    for r in sorted(records, key=lambda r: (r["size"], r["robots"], r["method"], r["seed"])):
        m = r.get("metrics") or {}
        if r.get("status") != "ok":
            table.rows.append([r["key"], f"failed: {r.get('error', '')}"[:120], *("" for _ in METRICS), "", "",
                               _wall(r)])
            table.csv_rows.append({"key": r["key"], "method": r["method"], "size": r["size"], "seed": r["seed"],
                                   "robots": r["robots"], "status": "failed", "error": r.get("error", "")})
            continue
        cells = [fmt(float(m[x.key]), math.nan, x).removesuffix(" ± –") if m.get(x.key) is not None else "–"
                 for x in METRICS]
        frac = m.get("explored_fraction")
        table.rows.append([r["key"], "ok", *cells, f"{100 * frac:.1f} %" if frac is not None else "–",
                           "yes" if m.get("terminated") else f"no ({_reasons(m.get('end_reason'))})", _wall(r)])
        table.csv_rows.append({"key": r["key"], "method": r["method"], "size": r["size"], "seed": r["seed"],
                               "robots": r["robots"], "status": "ok", "scene": r.get("scene", ""),
                               **{x.key: m.get(x.key) for x in METRICS}, "explored_fraction": frac,
                               "terminated": m.get("terminated"), "wall_s": r.get("wall_s")})
    return table


def _reasons(text: Any) -> str:
    """An end reason, with the repeats of a merged run (NBO×4: one per region) counted once."""
    parts = [p.strip() for p in str(text or "").split(";") if p.strip()]
    return "; ".join(f"{p} ×{parts.count(p)}" if parts.count(p) > 1 else p for p in dict.fromkeys(parts))


def _wall(r: dict[str, Any]) -> str:
    w = r.get("wall_s")
    return f"{w:.0f}" if isinstance(w, int | float) else "–"
