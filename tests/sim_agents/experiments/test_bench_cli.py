"""``asyncscan bench`` end to end: the smoke suite writes every output, and a second call resumes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from asyncscan.cli import main


def _bench(*args: str, timeout: float = 150) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "asyncscan", "bench", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("argv", [
    ["--suite", "nope"],
    ["--jobs", "0"],
    ["--seeds", "-1"],
    ["--methods", "magic"],
    ["--sizes", "huge"],
    ["--robots", "two"],
])
def test_bad_arguments_are_one_line_and_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["bench", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "error" in err


def test_out_that_is_a_file_is_a_usage_error(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "file"
    target.write_text("x")
    assert main(["bench", "--suite", "smoke", "--out", str(target)]) == 2
    assert capsys.readouterr().err.strip().endswith("is not a folder")


def test_smoke_suite_writes_everything_and_resumes(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bench"
    first = _bench("--suite", "smoke", "--out", str(out), "--jobs", "2", "--no-progress")
    assert first.returncode == 0, first.stderr[-2000:]
    assert "4 runs ok, 0 failed, 4 run now, 0 resumed" in first.stdout
    for name in ("table1", "table2", "table3", "runs", "timeshare"):
        assert (out / f"{name}.md").read_text().startswith("# ")
        assert (out / f"{name}.csv").read_text().count("\n") >= 2
    assert "ttest_rel" in (out / "orderings.md").read_text()
    records = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert sorted(r["key"] for r in records) == ["noflow_fixture_s0_r2", "noflow_fixture_s1_r2",
                                                 "ours_fixture_s0_r2", "ours_fixture_s1_r2"]
    assert all(r["status"] == "ok" and r["metrics"]["terminated"] and r["wall_s"] > 0 for r in records)
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(
        [f"{r['key']}.json.gz" for r in records] + [f"{r['key']}.clouds.npz" for r in records])
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert figures == ["gantt_ours_noflow_fixture_s0.png", "orderings.png", "paths_fixture_s0.png", "timeshare.png"]
    table3 = (out / "table3.md").read_text()
    assert "| fixture | NoFlow |" in table3 and "not run in this suite" in table3  # smoke runs 2 methods
    timeshare = (out / "timeshare.md").read_text()
    assert "| fixture | Ours |" in timeshare and "| fixture | NoFlow |" in timeshare and "driving" in timeshare

    assert main(["bench", "--suite", "smoke", "--out", str(out), "--no-progress"]) == 0  # in-process: no pool
    assert "0 run now, 4 resumed" in capsys.readouterr().out
    assert len((out / "runs.jsonl").read_text().splitlines()) == 4  # nothing re-run

    # the saved clouds score the same at the same tau, lower at a tighter one; a run without them keeps its score
    before = {r["key"]: r["metrics"] for r in records}
    assert main(["bench", "--out", str(out), "--rescore", "--no-progress"]) == 0
    assert "rescored 4 runs, O-Comp +0.00 points on average" in capsys.readouterr().out
    from sim_agents.experiments.suite import load_records
    again = {r["key"]: r for r in load_records(out)}
    for key, rec in again.items():
        assert rec["metrics"]["o_comp"] == pytest.approx(before[key]["o_comp"], abs=1e-9), key
        assert rec["rescored"]["tau"] == 0.05 and rec["rescored"]["o_comp_before"] == before[key]["o_comp"]
    (out / "runs" / "ours_fixture_s1_r2.clouds.npz").unlink()
    assert main(["bench", "--out", str(out), "--rescore", "--tau", "0.01", "--no-progress"]) == 0
    assert "rescored 3 runs" in (text := capsys.readouterr().out) and "1 saved without their object clouds" in text
    tight = {r["key"]: r["metrics"] for r in load_records(out)}
    for key in before:
        if key == "ours_fixture_s1_r2":
            assert tight[key]["o_comp"] == pytest.approx(before[key]["o_comp"]) and tight[key]["o_comp_tau_m"] == 0.05
        else:
            assert tight[key]["o_comp"] < before[key]["o_comp"] and tight[key]["o_comp_tau_m"] == 0.01
    rows = {line.split(",")[0]: line.split(",") for line in (out / "runs.csv").read_text().splitlines()[1:]}
    assert float(rows["ours_fixture_s0_r2"][7]) == pytest.approx(tight["ours_fixture_s0_r2"]["o_comp"], rel=1e-4)
    assert main(["bench", "--out", str(out), "--tau", "0.01"]) == 2  # --tau without --rescore
    assert "--tau is for --rescore" in capsys.readouterr().err


def test_a_config_file_reaches_every_run_and_bad_ones_are_usage_errors(tmp_path, capsys) -> None:
    from asyncscan.bench_cmd import _with_config
    from sim_agents.experiments.suite import SUITES

    smoke = SUITES["smoke"]  # a suite with settings of its own (tiny cameras)
    from pathlib import Path

    merged = _with_config(smoke, str(Path(__file__).resolve().parents[3] / "configs" / "solid-bodies.toml"))
    assert merged["sim"]["body"]["robot_contacts"] is True
    assert merged["sim"]["head_camera"] == smoke.overrides["sim"]["head_camera"]  # the suite's own settings stay
    from dataclasses import replace

    assert replace(smoke, overrides=merged).config_tag() != smoke.config_tag()  # kept apart in one --out
    for text, says in (("[mission]\nsynchronous = true\n", "define the methods"),
                       ("[mission]\nregion_labels = [0]\n", "define the methods"),
                       ("[sim.body]\nrobot_wait_s = -1\n", "robot_wait_s"),
                       ("[warp]\nx = 1\n", "unknown sections")):
        bad = tmp_path / "bad.toml"
        bad.write_text(text)
        assert main(["bench", "--suite", "quick", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and says in err, err
    assert not (tmp_path / "o").exists()  # nothing ran


def _pool_workers(root: int) -> list[int]:
    """Pids of the process pool's workers under ``root`` (from /proc: their command line runs spawn_main)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = [], [root]
    while todo:
        for pid in children.get(todo.pop(), []):
            todo.append(pid)
            try:
                if b"spawn_main" in Path(f"/proc/{pid}/cmdline").read_bytes():
                    found.append(pid)
            except OSError:
                continue
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_a_killed_suite_takes_its_workers_with_it(tmp_path) -> None:
    """SIGKILL the suite while its worker runs a mission: the worker ends within seconds instead of going on
    with the runs it holds (the pool never stops a running worker)."""
    proc = subprocess.Popen([sys.executable, "-m", "asyncscan", "bench", "--suite", "smoke", "--jobs", "1",
                             "--no-progress", "--out", str(tmp_path / "b")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 60
        while not workers and time.monotonic() < deadline:
            time.sleep(0.2)
            workers = _pool_workers(proc.pid)
        assert workers, "no pool worker started"
        time.sleep(2.0)  # inside its first run
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        deadline = time.monotonic() + 10
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not [w for w in workers if _alive(w)], "workers outlived the suite"
    finally:
        for w in workers:
            if _alive(w):
                os.kill(w, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
