"""Fill views split by how they ended, with the robot time each outcome took."""

from __future__ import annotations

import gzip
import json

import pytest

from sim_agents.experiments.fill_fates import fill_fates, main


def _events() -> list[dict]:
    return [
        {"t": 0.0, "type": "mission_started"},
        {"t": 0.0, "type": "robot_joined", "robot": "r0", "mode": "explorer"},
        {"t": 0.0, "type": "robot_joined", "robot": "r1", "mode": "explorer"},
        {"t": 10.0, "type": "robot_idle", "robot": "r1"},
        {"t": 20.0, "type": "idle_filled", "robot": "r1", "task": "t5", "instance": 3},
        {"t": 20.0, "type": "robot_busy", "robot": "r1"},
        {"t": 32.0, "type": "task_done", "robot": "r1", "task": "t5", "task_kind": "reconstruction"},
        {"t": 32.0, "type": "idle_filled", "robot": "r1", "task": "t6", "instance": 4},
        {"t": 40.0, "type": "fill_yielded", "robot": "r1", "tasks": ["t6"]},
        {"t": 70.0, "type": "idle_filled", "robot": "r1", "task": "t7", "instance": 3},
        {"t": 90.0, "type": "fill_cut", "robot": "r1", "tasks": ["t7"]},
        {"t": 90.0, "type": "idle_filled", "robot": "r0", "task": "t8", "instance": 9},  # still open at the end
        {"t": 100.0, "type": "mission_finished"},
    ]


def test_fill_views_are_split_by_how_they_ended() -> None:
    fates = fill_fates(_events())
    assert dict(fates.count) == {"done": 1, "yielded": 1, "cut": 2}
    assert fates.seconds["done"] == 12.0 and fates.seconds["yielded"] == 8.0 and fates.seconds["cut"] == 30.0
    assert fates.robot_s == 200.0 and fates.idle_s == 10.0
    assert fates.share("done") == pytest.approx(0.06)
    assert fates.strict_t_lb() == pytest.approx((10.0 + 8.0 + 30.0) / 200.0)  # fill time with no view as idle


def test_the_command_reads_bench_run_files(tmp_path, capsys) -> None:
    run = tmp_path / "ours_small_s0_r4.json.gz"
    with gzip.open(run, "wt") as fh:
        json.dump({"events": _events()}, fh)
    assert main([str(run), str(run)]) == 0
    out = capsys.readouterr().out
    assert "2 runs; fill views done 2, failed 0, cut 4, yielded 2" in out and "as idle 0.2400" in out
