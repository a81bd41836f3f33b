"""The command-line contract: defaults, one-line errors with exit code 2, a lockstep run end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from asyncscan.cli import build_parser, main
from asyncscan.run_cmd import stall_warning
from sim_agents.scenes import two_room_scene


def _run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "asyncscan", *args], capture_output=True, text=True, timeout=timeout)


def test_every_option_has_a_default() -> None:
    args = build_parser().parse_args(["run"])
    assert (args.lockstep, args.scene_size, args.seed, args.robots, args.method) == (False, "medium", 0, 4, "ours")
    assert (args.out, args.api_port, args.no_progress) == ("out", 8000, False)
    assert args.time_scale == 3.0  # what the center keeps up with on a 2-core machine (DEFAULT_RUN_TIME_SCALE)
    center = build_parser().parse_args(["center"])
    assert center.mission_id is None and center._listen_default == ["tcp/127.0.0.1:7447"]
    agent = build_parser().parse_args(["agent", "--robot-id", "r0"])
    assert agent.driver == "sim" and agent._connect_default == ["tcp/127.0.0.1:7447"]


def test_a_center_that_fell_behind_is_reported() -> None:
    """A distributed run whose center stalled for 5 % of its time or more says so, with the time scale to try;
    others say nothing."""
    stalled = {"mode": "distributed", "time_scale": 5.0, "t_c_min": 5.0, "center_stalls": {"count": 3, "seconds": 61.2}}
    text = stall_warning(stalled)
    assert text is not None and "3 time(s)" in text and "61 simulated seconds" in text
    assert "--time-scale 2.5" in text
    assert stall_warning({**stalled, "center_stalls": {"count": 0, "seconds": 0.0}}) is None
    assert stall_warning({**stalled, "center_stalls": {"count": 1, "seconds": 11.0}}) is None  # under 5 % of 300 s
    assert stall_warning({**stalled, "mode": "lockstep"}) is None
    assert stall_warning({"mode": "distributed"}) is None  # metrics of an older center


@pytest.mark.parametrize("argv", [
    ["run", "--robots", "0"],
    ["run", "--scene-size", "huge"],
    ["run", "--seed", "minus-one"],
    ["run", "--time-scale", "nan"],
    ["run", "--method", "magic"],
    ["run", "--method", "nbo4"],  # an experiment harness, not one mission
    ["run", "--scene", "/nonexistent/scene"],
    ["run", "--config", "/nonexistent.toml"],
    ["center", "--api-host", "0.0.0.0"],  # public bind without a token
    ["center", "--api-port", "70000"],
    ["center", "--listen", "carrier-pigeon"],
    ["agent", "--robot-id", "r/*"],
    ["agent", "--robot-id", "r0", "--scene", "/nonexistent"],
    ["agent"],
    ["scene", "generate", "--size", "huge", "-o", "/tmp/never"],
    ["frobnicate"],
])
def test_bad_arguments_exit_2_with_one_line(argv: list[str]) -> None:
    result = _run(*argv)
    assert result.returncode == 2, (argv, result.stdout, result.stderr)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "error" in lines[0], result.stderr


def test_bad_toml_config_is_a_usage_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[mission\nnope")
    assert main(["run", "--lockstep", "--config", str(bad)]) == 2
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[mission]\nwarp_speed = 9\n")
    assert main(["run", "--lockstep", "--config", str(unknown), "--scene", str(_saved_scene(tmp_path))]) == 2


def _saved_scene(tmp_path: Path) -> Path:
    folder = tmp_path / "two_rooms"
    if not folder.exists():
        two_room_scene(samples_per_object=200).save(folder)
    return folder


def test_lockstep_run_writes_the_report(tmp_path: Path) -> None:
    scene = _saved_scene(tmp_path)
    cfg = tmp_path / "fast.toml"
    cfg.write_text("[mission]\ntasks_per_robot = 3\n[agent]\nsweep_frames = 4\n")
    result = _run("run", "--lockstep", "--scene", str(scene), "--robots", "2", "--seed", "4", "--out",
                  str(tmp_path / "out"), "--mission-id", "cli", "--no-progress", "--config", str(cfg))
    assert result.returncode == 0, result.stderr
    assert "mission cli: finished" in result.stdout
    metrics = json.loads((tmp_path / "out" / "cli" / "metrics.json").read_text())
    assert metrics["terminated"] and metrics["robots_count"] == 2 and metrics["seed"] == 4
    assert metrics["scene"] == "two_room"
    assert (tmp_path / "out" / "cli" / "map.png").is_file()


def test_progress_bar_is_shown(tmp_path: Path) -> None:
    scene = _saved_scene(tmp_path)
    result = _run("run", "--lockstep", "--scene", str(scene), "--robots", "2", "--out", str(tmp_path / "o"),
                  "--mission-id", "bar")
    assert result.returncode == 0
    assert "explored" in result.stderr and "tasks" in result.stderr and "%" in result.stderr


def test_solve_commands_print_the_contract_json(benchdata: Path) -> None:
    tsp = _run("solve", "tsp", str(benchdata / "tsplib" / "eil51.tsp"), "--time-limit", "0.2")
    assert tsp.returncode == 0, tsp.stderr
    out = json.loads(tsp.stdout)
    assert sorted(out["tour"]) == list(range(51)) and out["cost"] <= 426 * 1.02
    md = _run("solve", "mdmtsp", str(benchdata / "mdmtsp" / "DAT" / "Barreto" / "Min27-5-f.dat"), "--time-limit", "0.3")
    assert md.returncode == 0, md.stderr
    tours = json.loads(md.stdout)["tours"]
    assert [t[0] for t in tours] == [0, 1, 2, 3, 4]
    assert sorted(c for t in tours for c in t[1:]) == list(range(5, 5 + 27))
    bad = _run("solve", "tsp", "/nonexistent.tsp")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_bench_report_only_refuses_to_blank_the_tables_of_other_runs(tmp_path: Path) -> None:
    """A folder of paper-suite runs reported with the default (quick) matrix: an error, the tables untouched."""
    out = tmp_path / "bench"
    out.mkdir()
    record = {"key": "ours_small_s7_r4", "method": "ours", "size": "small", "seed": 7, "robots": 4,
              "config": "0000000000", "status": "ok", "metrics": {"t_c_min": 2.0}}
    (out / "runs.jsonl").write_text(json.dumps(record) + "\n", encoding="utf-8")
    (out / "table1.md").write_text("kept\n", encoding="utf-8")
    res = _run("bench", "--report-only", "--out", str(out), "--no-progress")
    assert res.returncode == 2
    assert "none of the 1 runs" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert (out / "table1.md").read_text(encoding="utf-8") == "kept\n"


def test_bench_report_only_reads_the_matrix_from_the_folder(tmp_path: Path) -> None:
    """Without --suite, report-only reports every run the folder holds with its suite.json's settings: here a
    paper-suite folder resumed with a second seed, whose suite.json lists only the first."""
    from sim_agents.experiments.suite import SUITES, RunSpec, write_suite_file

    out = tmp_path / "bench"
    out.mkdir()
    suite = SUITES["paper"].narrowed(methods=["ours"], sizes=["small"], seeds=[3])
    write_suite_file(out, suite)
    lines = []
    for seed, t_c in ((3, 2.0), (11, 3.0)):
        metrics = {"t_c_min": t_c, "d_c_m": 100.0, "d_lb": 0.1, "t_lb": 0.01, "o_comp": 80.0, "o_rms": 0.015,
                   "terminated": True}
        lines.append({"key": RunSpec("ours", "small", seed, 4).key, "method": "ours", "size": "small", "seed": seed,
                      "robots": 4, "config": suite.config_tag(), "status": "ok", "metrics": metrics})
    (out / "runs.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines), encoding="utf-8")
    res = _run("bench", "--report-only", "--out", str(out), "--no-progress")
    assert res.returncode == 0, res.stderr
    assert "suite paper: 2 runs ok" in res.stdout
    row = next(line for line in (out / "table1.md").read_text(encoding="utf-8").splitlines() if "| Ours |" in line)
    assert "2.5 ± 0.7" in row and row.split("|")[-3].strip() == "2"  # T-C over both seeds; n = 2
    (out / "suite.json").write_text("{broken", encoding="utf-8")
    bad = _run("bench", "--report-only", "--out", str(out), "--no-progress")
    assert bad.returncode == 2 and "suite.json" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
