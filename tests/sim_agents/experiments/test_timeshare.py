"""Where the robot time goes: one run's breakdown from its events and trails, and the table over runs."""

from __future__ import annotations

import pytest

from sim_agents.experiments.timeshare import time_share, timeshare_table


def _ev(t: float, kind: str, robot: str, **fields) -> dict:
    return {"t": t, "type": kind, "robot": robot, **fields}


def _detail() -> dict:
    """r0: drives 2 s (1.2 m), stands to 6 s, explores; idle 6-8; takes r1's reconstruction task, switches and
    stands to 14, drives 2 x 0.2 m as a reconstructor, scans, reconstructs at 18; idle to the end. r1: stands,
    fails an exploration at 5."""
    events = [
        _ev(0.0, "robot_joined", "r0"), _ev(0.0, "robot_joined", "r1"),
        _ev(5.0, "task_failed", "r1", task="t1", task_kind="exploration"),
        _ev(6.0, "task_done", "r0", task="t0", task_kind="exploration"),
        _ev(6.0, "robot_idle", "r0"), _ev(8.0, "robot_busy", "r0"),
        _ev(8.0, "tasks_stolen", "r0", donor="r1", tasks=["t2"]),
        _ev(8.0, "mode_switched", "r0", mode="reconstructor", previous="explorer"),
        _ev(18.0, "task_done", "r0", task="t2", task_kind="reconstruction"),
        _ev(18.0, "robot_idle", "r0"),
    ]
    trails = {"r0": [[0.0, 0.0, 0.0], [1.0, 0.6, 0.0], [2.0, 1.2, 0.0], [14.0, 1.4, 0.0], [15.0, 1.6, 0.0]],
              "r1": [[0.0, 5.0, 5.0]]}
    return {"events": events, "trails": trails}


def test_a_runs_time_splits_into_task_kinds_driving_standing_and_waiting() -> None:
    share = time_share(_detail(), 20.0, explorer_speed=0.6, reconstructor_speed=0.2)
    assert share.robot_s == pytest.approx(40.0)
    explo, recon = share.kinds["exploration"], share.kinds["reconstruction"]
    assert (explo.tasks, explo.failed) == (1, 1)
    assert explo.seconds == pytest.approx(6.0 + 5.0)  # r0 to its end, r1 standing to its failure
    assert explo.driving_s == pytest.approx(2.0) and explo.standing_s == pytest.approx(9.0)
    # 12 s after the idle span; the 12 s segment 2->14 s moved 0.2 m: 1 s at the reconstructor's 0.2 m/s, not 12
    assert recon.tasks == 1 and recon.seconds == pytest.approx(10.0)
    assert recon.driving_s == pytest.approx(2.0)
    assert explo.metres == pytest.approx(1.2) and recon.metres == pytest.approx(0.4)
    assert (share.stolen.tasks, share.stolen.metres, share.stolen.seconds) == (1, pytest.approx(0.4),
                                                                               pytest.approx(10.0))
    assert share.waiting_s == pytest.approx(2.0 + 2.0)  # r0 idle 6-8 and 18-20
    assert share.other_s == pytest.approx(15.0)  # r1 after its failure, not idle
    total = sum(k.seconds for k in share.kinds.values()) + share.waiting_s + share.other_s
    assert total == pytest.approx(share.robot_s)
    assert share.exploration_end_s == pytest.approx(6.0) and share.end_s == pytest.approx(20.0)
    assert time_share({"events": [], "trails": {}}, 5.0).exploration_end_s is None


def test_the_table_pools_runs_per_method_and_size_and_skips_runs_without_details() -> None:
    def record(method: str, seed: int, detail: bool = True, turning: float | None = 8.0) -> dict:
        metrics = {"t_c_min": 20.0 / 60.0} | ({} if turning is None else {"turning_in_place_s": turning})
        return {"method": method, "size": "small", "seed": seed, "robots": 2, "status": "ok",
                "metrics": metrics, "detail": "x" if detail else None}

    records = [record("ours", 0), record("ours", 1), record("dong", 0, detail=False),
               {**record("ours", 2), "status": "failed"}, record("nbo1", 0), record("nbo1", 1, turning=None)]
    table = timeshare_table(records, lambda r: _detail() if r["detail"] else None, ["ours", "dong", "nbo1"],
                            ["small"], robots=2)
    assert len(table.rows) == 2 and table.rows[0][:2] == ["small", "Ours"]
    assert table.rows[0][-1] == "2"
    assert table.rows[0][-3] == "20 %" and table.csv_rows[0]["turning_s"] == pytest.approx(16.0)  # 16 of 80 s
    assert table.rows[1][-3] == "–" and table.csv_rows[1]["turning_s"] is None  # a run without the count
    assert table.rows[0][-2] == "1.0, 25 %"  # one stolen task a run, 0.4 of its 1.6 m
    assert table.csv_rows[0]["stolen_metres"] == pytest.approx(0.8) and table.csv_rows[0]["metres"] == 3.2
    assert table.rows[0][2] == "2.0 × 5.5 s (1.0 driving + 4.5 standing)"
    assert "28 % / 25 % / 0 % / 10 % / 38 %" == table.rows[0][4]
    assert table.rows[0][5] == "6 / 20 s"  # the last exploration task (r0's at 6 s) against the end
    assert table.csv_rows[0]["exploration_end_s"] == pytest.approx(6.0) and table.csv_rows[0]["end_s"] == 20.0
    row = table.csv_rows[0]
    assert row["n"] == 2 and row["robot_s"] == pytest.approx(80.0) and row["reconstruction_tasks"] == 2
    assert table.markdown().startswith("# Where the robot time goes")


def test_a_robot_that_joins_late_counts_from_its_joining() -> None:
    detail = {"events": [_ev(0.0, "robot_joined", "r0"), _ev(8.0, "robot_joined", "r1"),
                         _ev(10.0, "task_done", "r0", task_kind="exploration"),
                         _ev(12.0, "task_done", "r1", task_kind="exploration")],
              "trails": {"r0": [[0.0, 0.0, 0.0]], "r1": [[8.0, 0.0, 0.0], [9.0, 0.6, 0.0]]}}
    share = time_share(detail, 12.0, explorer_speed=0.6, reconstructor_speed=0.2)
    assert share.robot_s == pytest.approx(12.0 + 4.0)
    assert share.kinds["exploration"].seconds == pytest.approx(10.0 + 4.0)
    assert share.kinds["exploration"].driving_s == pytest.approx(1.0)
    assert share.other_s == pytest.approx(2.0)  # r0 after its task


def test_the_mission_end_is_its_last_finish_event_not_a_scaled_t_c() -> None:
    from sim_agents.experiments.timeshare import mission_end

    detail = {"events": [{"t": 30.0, "type": "mission_finished"}, {"t": 50.0, "type": "mission_finished"}]}
    assert mission_end(detail, 12.5) == 50.0  # NBO x4: regions end apart; NBO x1: T-C is divided by the fleet
    assert mission_end({"events": []}, 12.5) == 12.5
