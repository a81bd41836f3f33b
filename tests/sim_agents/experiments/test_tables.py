"""Tables 1-3 and the fleet table: mean ± std (n) per method and size class, and rows that say why not."""

from __future__ import annotations

import csv
import io
import math

from sim_agents.experiments import tables

from .conftest import record

ALL = ("ours", "dong", "noflow")


def test_summary_is_mean_and_sample_std_over_ok_runs(ours_vs_dong) -> None:
    s = tables.summarise(ours_vs_dong, "ours", ("small",), 4, ALL)
    assert s.status == "ok" and s.n == 5 and s.terminated == 5
    assert math.isclose(s.mean["t_c_min"], 12.0)
    assert math.isclose(s.std["t_c_min"], math.sqrt(2.5))  # ddof = 1 over 10..14
    dong = tables.summarise(ours_vs_dong, "dong", ("small",), 4, ALL)
    assert dong.n == 5 and dong.failed == 1  # the failed run is counted, not averaged


def test_rows_for_missing_methods_say_why(ours_vs_dong) -> None:
    recs = ours_vs_dong + [record("noflow", "small", 0, status="failed")]
    assert tables.summarise(recs, "nbo4", ("small",), 4, ALL).status == tables.NOT_AVAILABLE
    assert tables.summarise(recs, "nbo4", ("small",), 4, (*ALL, "nbo4")).status == tables.NOT_RUN
    assert tables.summarise(recs, "noflow", ("small",), 4, ALL).status == "failed (1 run)"
    md = tables.table2(recs, ("small",), 4, ALL).markdown()
    assert md.count("not available in this build") == 2  # NBO×1 and NBO×4
    assert "| small | Ours | 74.0 ± 1.6 |" in md


def test_table1_markdown_and_csv(ours_vs_dong) -> None:
    t = tables.table1(ours_vs_dong, ("small", "medium"), 4, ALL)
    md = t.markdown()
    assert md.startswith("# Table 1")
    assert "| medium | Dong |" in md and "12.0 ± 1.6" in md  # T-C of Ours
    assert "5/5, 1 failed" in md  # Dong on small: one failed run beside the five ended ones
    assert "3.50 ± 0.00" in md  # O-RMS in cm
    rows = list(csv.DictReader(io.StringIO(t.csv())))
    assert [(r["scenes"], r["method"]) for r in rows] == [("small", "ours"), ("small", "dong"),
                                                          ("medium", "ours"), ("medium", "dong")]
    assert float(rows[0]["t_c_min_mean"]) == 12.0 and float(rows[0]["o_rms_mean"]) == 0.035  # SI units in CSV
    assert rows[0]["n"] == "5"


def test_table3_pools_the_size_classes_first(ours_vs_dong) -> None:
    t = tables.table3(ours_vs_dong, ("small", "medium"), 4, ALL)
    first = t.rows[len(tables.TABLE3) - 1]
    assert first[:2] == ["all", "Ours"] and first[-2] == "10"


def test_table3_pools_only_the_scenes_every_method_ran_on(ours_vs_dong) -> None:
    # NoRe ran on medium seeds 0-2 only (and failed on seed 2): its pooled row and Ours' cover medium 0-1 alone
    recs = ours_vs_dong + [record("nore", "medium", s, t_c_min=5.0) for s in (0, 1)]
    recs.append(record("nore", "medium", 2, status="failed"))
    t = tables.table3(recs, ("small", "medium"), 4, (*ALL, "nore"))
    pooled = {r["method"]: r for r in t.csv_rows if r["scenes"] == "all"}
    assert pooled["ours"]["n"] == 2 and math.isclose(pooled["ours"]["t_c_min_mean"], 10.5)  # medium 0, 1
    assert pooled["nore"]["n"] == 2 and pooled["noflow"]["status"] == tables.NOT_RUN
    by_size = {(r["scenes"], r["method"]): r for r in t.csv_rows}
    assert by_size[("small", "ours")]["n"] == 5 and by_size[("medium", "ours")]["n"] == 5  # every run, per class
    assert "pooled over the 2 scenes every method here ended a run on (medium 0-1)" in t.markdown()
    assert tables.common_scenes(recs, ("ours", "noflow"), ("small", "medium"), 4) == {
        (size, s) for size in ("small", "medium") for s in range(5)}  # NoFlow never ran: it narrows nothing


def test_table3_without_a_common_scene_has_no_pooled_rows(ours_vs_dong) -> None:
    recs = [r for r in ours_vs_dong if r["size"] == "small"] + [record("nore", "medium", 0)]
    t = tables.table3(recs, ("small", "medium"), 4, (*ALL, "nore"))
    assert not [r for r in t.rows if r[0] == "all"]
    assert "no scene on which every method here ended a run" in t.markdown()
    assert any(r[:2] == ["medium", "NoRe"] for r in t.rows)  # the per-class rows are all there


def test_seed_ranges() -> None:
    assert tables._seed_ranges([0, 1, 2, 5, 7, 8]) == "0-2, 5, 7-8"
    assert tables._seed_ranges([3]) == "3"


def test_single_run_has_no_std() -> None:
    t = tables.table1([record("ours", "small", 0, t_c_min=9.0)], ("small",), 4, ("ours",))
    assert "9.0 ± –" in t.markdown()


def test_fleet_table_reports_ours_gain() -> None:
    recs = [record(m, "small", s, robots=n, t_c_min=tc * (4 / n))
            for n in (2, 4, 8) for s in (0, 1) for m, tc in (("ours", 10.0), ("dong", 20.0), ("noflow", 12.5))]
    t = tables.fleet_table(recs, ("ours", "noflow", "dong"), "small", (2, 4, 8), ALL)
    gains = {(r["robots"], r["method"]): r.get("ours_t_c_gain") for r in t.csv_rows}
    assert math.isclose(gains[(8, "dong")], 0.5) and math.isclose(gains[(2, "noflow")], 0.2)
    assert "+50 %" in t.markdown()
    xs, ms, _ = tables.fleet_series(recs, "ours", "small", (2, 4, 8, 16))
    assert xs == [2, 4, 8] and ms == [20.0, 10.0, 5.0]


def test_write_makes_both_files(tmp_path, ours_vs_dong) -> None:
    paths = tables.runs_table(ours_vs_dong).write(tmp_path, "runs")
    assert [p.name for p in paths] == ["runs.md", "runs.csv"]
    assert "failed: RuntimeError: boom" in paths[0].read_text()
