"""The figures a failing claim's "why" prints, read from the report's own runs."""

from __future__ import annotations

import json
import math

from sim_agents.experiments import evidence, stats

from .conftest import record

ALL = ("ours", "dong", "noflow", "noex", "nbo1", "nbo4", "nore")


def _share(method: str, size: str, n: int, robot_s: float, **cols: float) -> dict:
    """A ``timeshare.csv`` row: ``exploration_tasks=…``, ``reconstruction_s=…``, ``waiting_s=…``."""
    return {"scenes": size, "method": method, "robots": 4, "n": n, "robot_s": robot_s} | cols


def _small_runs() -> list[dict]:
    """Ours a little faster than Dong on small seeds 0-3 (not significantly), NoRe on seeds 0-1 only."""
    recs = []
    for s in range(4):
        recs.append(record("ours", "small", s, t_c_min=3.0 + 0.3 * (-1) ** s, d_c_m=140.0))
        recs.append(record("dong", "small", s, t_c_min=3.05 + 0.1 * s, d_c_m=100.0, t_lb=0.4 + 0.01 * s))
    recs += [record("nore", "small", s, t_c_min=2.5) for s in (0, 1)]
    return recs


def _small_shares() -> list[dict]:
    return [_share("ours", "small", 4, 2800.0, exploration_tasks=190, exploration_failed=2, reconstruction_tasks=40,
                   reconstruction_failed=0, reconstruction_s=700.0, waiting_s=28.0, exploration_end_s=160.0,
                   end_s=175.0),
            _share("dong", "small", 4, 2900.0, exploration_tasks=150, exploration_failed=0, waiting_s=1160.0,
                   exploration_end_s=180.0, end_s=181.0)]


def test_groups_average_each_method_and_size_and_keep_the_timeshare_row() -> None:
    g = evidence.groups(_small_runs(), _small_shares(), 4)
    ours = g[("ours", "small")]
    assert ours.n == 4 and math.isclose(ours.t_c_min, 3.0) and ours.share is not None
    assert math.isclose(ours.per_run("exploration"), 48.0) and math.isclose(ours.per_run("reconstruction"), 10.0)
    assert math.isclose(ours.fraction("reconstruction_s"), 0.25)
    assert set(g[("nore", "small")].t_c_by_seed or {}) == {0, 1}
    assert math.isnan(g[("nore", "small")].per_run("exploration"))  # no timeshare row: no figure


def test_the_dong_claim_reads_its_figures_off_these_runs() -> None:
    text = evidence.explain("dong-tc", ["small"], evidence.groups(_small_runs(), _small_shares(), 4), 4)
    assert text.startswith("small: T-C 3.00 against 3.20 min")
    assert "reconstruction took 25 % of its robot time (10.0 tasks a run)" in text
    assert "48.0 exploration views a run against Dong's 37.5 (+28 %)" in text
    assert "last exploration task ended at 160 s and its mission at 175 s, Dong's at 181 s" in text
    assert "Dong's robots waited 40 % of their time, Ours' 1 %" in text
    # NoRe is compared on the seeds it ran, not its two runs against Ours' four
    assert "on the 2 seeds NoRe ran" in text and "NoRe 2.50, Ours 3.00, Dong 3.10 min" in text


def test_nbo1_figures_undo_the_division_by_the_fleet_size() -> None:
    recs = [record("ours", "small", s, t_c_min=3.0, d_c_m=140.0, o_comp=80.0) for s in range(3)]
    recs += [record("nbo1", "small", s, t_c_min=1.5, d_c_m=17.0, o_comp=74.0,
                    ) for s in range(3)]
    for r in recs[3:]:
        r["metrics"]["robots"] = [{"id": "r0", "distance_m": 68.0}]
    g = evidence.groups(recs, [], 4)
    tc = evidence.explain("nbo1-tc", ["small"], g, 4)
    assert "NBO×1's one robot took 6.00 min (÷ 4 = 1.50) against Ours' 3.00 with 4 robots, 2.0× as long" in tc
    assert "O-Comp 74.0 against 80.0 %" in tc
    assert "Ours' fleet spent 12.0 robot-min in all against the one robot's 6.0" in tc
    dc = evidence.explain("nbo1-dc", ["small"], g, 4)
    assert "drove 68 m (÷ 4 = 17); Ours' 4 robots 140 m together, 35 m each" in dc


def test_no_runs_no_figures() -> None:
    g = evidence.groups([record("ours", "small", 0)], [], 4)
    assert evidence.explain("noflow-tc", ["small"], g, 4) == ""
    assert evidence.explain("unknown-claim", ["small"], g, 4) == ""
    assert evidence.explain("dong-tc", ["medium"], g, 4) == ""


def test_the_report_prints_the_figures_after_the_mechanism(tmp_path) -> None:
    recs = _small_runs()
    reports = stats.evaluate(recs, ("small",), 4, ALL)
    rep = next(r for r in reports if r.claim.id == "dong-tc")
    assert rep.verdict == "not significant" and stats.failing_scopes(rep) == ["small"]
    g = evidence.groups(recs, _small_shares(), 4)
    found = {r.claim.id: evidence.explain(r.claim.id, stats.failing_scopes(r), g, 4)
             for r in reports if r.verdict != "yes"}
    md, js = stats.write_orderings(reports, tmp_path, 4, found)
    line = next(x for x in md.read_text().splitlines() if x.startswith("- **Ours below Dong in T-C"))
    assert ". Why: our Dong runs exploration tasks only" in line
    assert "(BENCHMARKS.md, sessions 20 and 25). In these runs: small: T-C 3.00 against 3.20 min" in line
    data = {d["claim"]["id"]: d for d in json.loads(js.read_text())}
    assert data["dong-tc"]["evidence"].startswith("small: T-C 3.00")
    assert "evidence" not in data["dong-tlb"]  # holds: nothing to explain


def test_failing_scopes_fall_back_to_every_class_with_pairs() -> None:
    """A pooled claim can fail while no single class fails: its figures are then read on every class."""
    res = [stats.ClaimTest("x", "small", 3, holds="not significant"), stats.ClaimTest("x", "medium", 0, holds="n/a"),
           stats.ClaimTest("x", "all", 3, holds="not significant")]
    claim = stats.CLAIMS[3]
    assert stats.failing_scopes(stats.ClaimReport(claim, "not significant", res)) == ["small"]
    res[0].holds = "yes"
    assert stats.failing_scopes(stats.ClaimReport(claim, "not significant", res)) == ["small"]
