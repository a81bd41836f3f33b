"""The figures behind a claim that does not hold, read from the runs the report is about.

Why: ``stats.WHY`` says which mechanism makes an ordering fail; the numbers that show it (how much of Ours'
robot time went to reconstruction, how many exploration views it made against Dong, how long NBO×1's one
robot really drove) change with the code and the seeds. Printed beside the mechanism from the very runs of
the report, they cannot go stale the way figures written into the text did (a report of session 28's runs
quoted session 25's "about 10 s").

Inputs: the run records (``runs.jsonl``) and the rows of the ``timeshare`` table (``timeshare.csv``: robot
time per task kind, waiting, when the last exploration task ended). A figure whose runs are missing is left
out; a claim with no figures gets none.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .suite import METHOD_LABELS

__all__ = ["Group", "groups", "explain"]


@dataclass(frozen=True)
class Group:
    """One method on one size class: means over its finished runs, and its ``timeshare`` row (if any)."""

    method: str
    size: str
    n: int
    t_c_min: float
    d_c_m: float
    o_comp: float
    t_lb: float
    explored: float
    robot_distance_m: float
    """Metres the robots really drove, summed (NBO×1's one robot: before the division by the fleet size)."""
    share: Mapping[str, Any] | None = None
    t_c_by_seed: Mapping[int, float] | None = None

    def per_run(self, kind: str) -> float:
        """Tasks of ``kind`` a run (done and failed), from the timeshare row; NaN without one."""
        if not self.share or not self.share.get("n"):
            return math.nan
        return (self.share.get(f"{kind}_tasks", 0) + self.share.get(f"{kind}_failed", 0)) / self.share["n"]

    def fraction(self, key: str) -> float:
        """``key`` (e.g. ``reconstruction_s``, ``waiting_s``) as a share of the robot time; NaN without a row."""
        if not self.share or not self.share.get("robot_s"):
            return math.nan
        return float(self.share.get(key) or 0.0) / float(self.share["robot_s"])


def _mean(values: list[float]) -> float:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.mean(vals)) if vals else math.nan


def _driven(metrics: Mapping[str, Any]) -> float:
    per_robot = [r.get("distance_m") for r in metrics.get("robots") or []]
    if per_robot and all(isinstance(d, (int, float)) for d in per_robot):
        return float(sum(per_robot))
    return math.nan


def groups(records: Sequence[Mapping[str, Any]], share_rows: Sequence[Mapping[str, Any]],
           robots: int) -> dict[tuple[str, str], Group]:
    """Every (method, size class) of the finished runs with ``robots`` robots."""
    runs: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    seeds: dict[tuple[str, str], dict[int, float]] = {}
    for r in records:
        if r.get("status") == "ok" and r.get("robots") == robots:
            runs.setdefault((r["method"], r["size"]), []).append(r["metrics"])
            seeds.setdefault((r["method"], r["size"]), {})[int(r["seed"])] = float(r["metrics"].get("t_c_min", math.nan))
    shares = {(row["method"], row["scenes"]): row for row in share_rows if row.get("robots", robots) == robots}
    out = {}
    for (method, size), ms in runs.items():
        def col(name: str, ms: list[Mapping[str, Any]] = ms) -> float:
            return _mean([float(m[name]) if m.get(name) is not None else math.nan for m in ms])
        out[(method, size)] = Group(method, size, len(ms), col("t_c_min"), col("d_c_m"), col("o_comp"), col("t_lb"),
                                    col("explored_fraction"), _mean([_driven(m) for m in ms]),
                                    shares.get((method, size)), seeds[(method, size)])
    return out


def _pct(v: float) -> str:
    return f"{100 * v:.0f} %"


def _ok(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def _label(method: str) -> str:
    return METHOD_LABELS.get(method, method)


@dataclass(frozen=True)
class _Pair:
    """What a claim's figures read on one size class: Ours, the method it is compared with (None for a
    threshold claim), every method's group there and the fleet size."""

    ours: Group
    other: Group | None
    here: Mapping[str, Group]
    robots: int


def _dong_tc(p: _Pair) -> list[str]:
    ours, dong, nore = p.ours, p.other, p.here.get("nore")
    assert dong is not None
    out = [f"T-C {ours.t_c_min:.2f} against {dong.t_c_min:.2f} min"]
    recon = ours.fraction("reconstruction_s")
    if _ok(recon):
        out.append(f"Ours' reconstruction took {_pct(recon)} of its robot time "
                   f"({ours.per_run('reconstruction'):.1f} tasks a run)")
    ev_o, ev_d = ours.per_run("exploration"), dong.per_run("exploration")
    if _ok(ev_o, ev_d) and ev_d > 0:
        out.append(f"it made {ev_o:.1f} exploration views a run against Dong's {ev_d:.1f} "
                   f"({100 * (ev_o / ev_d - 1):+.0f} %)")
    ends = [(x.share or {}).get(k) for x in (ours, dong) for k in ("exploration_end_s", "end_s")]
    if all(isinstance(e, (int, float)) for e in ends):
        out.append(f"its last exploration task ended at {ends[0]:.0f} s and its mission at {ends[1]:.0f} s, "
                   f"Dong's at {ends[3]:.0f} s")
    wait = dong.fraction("waiting_s")
    if _ok(wait):
        out.append(f"Dong's robots waited {_pct(wait)} of their time, Ours' {_pct(ours.fraction('waiting_s'))}")
    if nore is not None and nore.t_c_by_seed:
        common = sorted(set(nore.t_c_by_seed) & set(ours.t_c_by_seed or {}) & set(dong.t_c_by_seed or {}))
        if common:
            def on(x: Group) -> float:
                return _mean([x.t_c_by_seed[s] for s in common])  # type: ignore[index]
            out.append(f"on the {len(common)} seeds NoRe ran (Ours' exploration without reconstruction tasks): "
                       f"NoRe {on(nore):.2f}, Ours {on(ours):.2f}, Dong {on(dong):.2f} min")
    return out


def _nbo1_tc(p: _Pair) -> list[str]:
    ours, nbo, robots = p.ours, p.other, p.robots
    assert nbo is not None
    out = [f"NBO×1's one robot took {nbo.t_c_min * robots:.2f} min (÷ {robots} = {nbo.t_c_min:.2f}) against "
           f"Ours' {ours.t_c_min:.2f} with {robots} robots, {robots * nbo.t_c_min / ours.t_c_min:.1f}× as long, "
           f"for O-Comp {nbo.o_comp:.1f} against {ours.o_comp:.1f} %",
           f"Ours' fleet spent {robots * ours.t_c_min:.1f} robot-min in all against the one robot's "
           f"{robots * nbo.t_c_min:.1f}"]
    rn, ro = nbo.per_run("reconstruction"), ours.per_run("reconstruction")
    if _ok(rn, ro):
        out.append(f"{rn:.1f} reconstruction tasks a run against Ours' {ro:.1f}")
    return out


def _nbo1_dc(p: _Pair) -> list[str]:
    ours, nbo, robots = p.ours, p.other, p.robots
    assert nbo is not None
    driven = nbo.robot_distance_m if _ok(nbo.robot_distance_m) else nbo.d_c_m * robots
    return [f"NBO×1's one robot drove {driven:.0f} m (÷ {robots} = {nbo.d_c_m:.0f}); Ours' {robots} robots "
            f"{ours.d_c_m:.0f} m together, {ours.d_c_m / robots:.0f} m each"]


def _nbo4_tc(p: _Pair) -> list[str]:
    assert p.other is not None
    return [f"T-C {p.ours.t_c_min:.2f} against {p.other.t_c_min:.2f} min; NBO×4's robots waited "
            f"{_pct(p.other.fraction('waiting_s'))} of their time for the last region (T-LB {p.other.t_lb:.3f})"]


def _nbo4_dc(p: _Pair) -> list[str]:
    assert p.other is not None
    return [f"NBO×4's robots drove {p.other.d_c_m:.0f} m together against Ours' {p.ours.d_c_m:.0f}"]


def _noflow(p: _Pair) -> list[str]:
    ours, nf = p.ours, p.other
    assert nf is not None
    return [f"T-C {nf.t_c_min:.2f} against Ours' {ours.t_c_min:.2f} min; NoFlow's robots waited "
            f"{_pct(nf.fraction('waiting_s'))} of their time (T-LB {nf.t_lb:.3f} against {ours.t_lb:.3f}) and drove "
            f"{nf.d_c_m:.0f} m against Ours' {ours.d_c_m:.0f}"]


def _noex(p: _Pair) -> list[str]:
    assert p.other is not None
    return [f"T-C {p.other.t_c_min:.2f} against Ours' {p.ours.t_c_min:.2f} min; NoEx explored "
            f"{_pct(p.other.explored)} of the floor against Ours' {_pct(p.ours.explored)}"]


def _tlb(p: _Pair) -> list[str]:
    ours, b = p.ours, p.other
    out = [f"Ours' T-LB {ours.t_lb:.3f}" + ("" if b is None else f" against {_label(b.method)}'s {b.t_lb:.3f}")]
    ex, end = ((ours.share or {}).get(k) for k in ("exploration_end_s", "end_s"))
    if isinstance(ex, (int, float)) and isinstance(end, (int, float)):
        out.append(f"its last exploration task ended at {ex:.0f} s of {end:.0f}")
    return out


def _ocomp(p: _Pair) -> list[str]:
    assert p.other is not None
    return [f"O-Comp {p.ours.o_comp:.1f} against {p.other.o_comp:.1f} %; Ours made "
            f"{p.ours.per_run('reconstruction'):.1f} reconstruction tasks a run"]


FIGURES: dict[str, tuple[str | None, Callable[[_Pair], list[str]]]] = {
    "dong-tc": ("dong", _dong_tc), "dong-tc25": ("dong", _dong_tc),
    "nbo1-tc": ("nbo1", _nbo1_tc), "nbo1-dc": ("nbo1", _nbo1_dc),
    "nbo4-tc": ("nbo4", _nbo4_tc), "nbo4-dc": ("nbo4", _nbo4_dc),
    "noflow-tc": ("noflow", _noflow), "noex-tc": ("noex", _noex),
    "dong-tlb": ("dong", _tlb), "ours-tlb": (None, _tlb), "dong-ocomp": ("dong", _ocomp),
}
"""Claim id -> (the method Ours is compared with, None for a threshold; the figures of one size class)."""


def explain(claim_id: str, scopes: Sequence[str], by_group: Mapping[tuple[str, str], Group], robots: int) -> str:
    """The figures behind ``claim_id`` on each of ``scopes`` (the size classes where it fails), one clause per
    size class ("small: …; medium: …"), or "" when these runs hold none of them."""
    if claim_id not in FIGURES:
        return ""
    other, figures = FIGURES[claim_id]
    parts = []
    for size in scopes:
        ours, b = by_group.get(("ours", size)), None if other is None else by_group.get((other, size))
        if ours is None or (other is not None and b is None):
            continue
        here = {m: grp for (m, s), grp in by_group.items() if s == size}
        found = figures(_Pair(ours, b, here, robots))
        if found:
            parts.append(f"{size}: " + ", ".join(found))
    return "; ".join(parts)
