"""Kill an agent and the center of a distributed mission with SIGKILL; the mission still finishes.

``asyncscan center`` and three ``asyncscan agent`` processes on loopback Zenoh, in the two-room scene.
At about 20 s of simulated time agent r2 is killed (the center marks it lost and hands its tasks to the
others); a little later the center is killed, the agents go on with their paths and buffer their scans
on disk, and ``asyncscan center --resume`` rebuilds the mission from its store: every scan the store
held is replayed, the buffered scans arrive, and the mission ends by itself.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from center.persistence import MissionStore, StoreError
from sim_agents.scenes import two_room_scene

from .conftest import LIGHT_CONFIG, free_port

pytestmark = pytest.mark.slow
TIME_SCALE = 4.0
MISSION = "resil"


def _sim_time(epoch: float) -> float:
    return (time.time() - epoch) * TIME_SCALE


def _spawn(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    with open(log, "wb") as fh:
        return subprocess.Popen([sys.executable, "-m", "asyncscan", *args], stdout=fh, stderr=subprocess.STDOUT,
                                start_new_session=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))


def _wait_until(what: str, predicate, timeout_s: float, procs: dict[str, subprocess.Popen[bytes]], logs: Path) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        for name, proc in procs.items():
            if proc.poll() not in (None, 0):
                raise AssertionError(f"{name} exited with {proc.returncode} while waiting for {what}:\n"
                                     + (logs / f"{name}.log").read_text(errors="replace")[-3000:])
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}:\n" + (logs / "center.log").read_text(errors="replace")[-3000:])


def _robots_stored(out: Path) -> set[str]:
    """Robots of which the center's store holds at least one scan."""
    if not MissionStore.exists(out):
        return set()
    try:
        store = MissionStore.open_readonly(out)
    except StoreError:  # the center is still creating it (a loaded CI machine got there first)
        return set()
    try:
        return set(store.highest_seqs())
    finally:
        store.close()


def _stored_scans(out: Path) -> int:
    if not MissionStore.exists(out):
        return 0
    store = MissionStore.open_readonly(out)
    try:
        return store.scan_count()
    finally:
        store.close()


def test_agent_and_center_killed_mid_mission(tmp_path: Path) -> None:
    scene_dir, logs, out = tmp_path / "scene", tmp_path / "logs", tmp_path / MISSION
    two_room_scene(samples_per_object=200).save(scene_dir)
    logs.mkdir()
    config = tmp_path / "light.toml"
    config.write_text(LIGHT_CONFIG)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    epoch = time.time() + 6.0
    timing = ["--time-scale", str(TIME_SCALE), "--epoch", repr(epoch)]
    # the paper's exploration score: with the view gain the two-room mission is so short that a robot can be out
    # of tasks by the time the center is killed, and an idle robot scans nothing to buffer (a CI run failed so)
    center_config = tmp_path / "center.toml"
    center_config.write_text("[exploration]\nw_gain = 0.0\n")
    center_args = ["center", "--mission-id", MISSION, "--listen", endpoint, "--no-api", "--data-dir", str(tmp_path),
                   "--expected-robots", "3", "--robot-ids", "r0,r1,r2", "--max-sim-minutes", "15",
                   "--config", str(center_config), *timing]
    procs = {"center": _spawn(center_args, logs / "center.log")}
    for i in range(3):
        procs[f"agent-r{i}"] = _spawn(
            ["agent", "--robot-id", f"r{i}", "--mission-id", MISSION, "--connect", endpoint, "--scene", str(scene_dir),
             "--start-index", str(i), "--seed", str(i), "--config", str(config), "--buffer-dir",
             str(tmp_path / "buffers"), *timing], logs / f"agent-r{i}.log")
    try:
        # on a loaded machine an agent can take longer than 20 simulated seconds to start: kill r2 only once
        # the center has stored its scans (else the store holds two robots, not three)
        _wait_until("a stored scan of every robot", lambda: _robots_stored(out) == {"r0", "r1", "r2"}, 120, procs,
                    logs)
        _wait_until("sim time 20 s", lambda: _sim_time(epoch) >= 20.0, 120, procs, logs)
        procs.pop("agent-r2").send_signal(signal.SIGKILL)
        killed_at = _sim_time(epoch)
        _wait_until("12 s after the kill", lambda: _sim_time(epoch) >= killed_at + 12.0, 60, procs, logs)
        assert procs["center"].poll() is None, "the mission ended before the center could be killed"
        center = procs.pop("center")
        center.send_signal(signal.SIGKILL)
        center.wait(timeout=10)
        before = _stored_scans(out)  # the dead center's store: exactly what it had accepted
        assert before > 0
        down_from = _sim_time(epoch)
        time.sleep(12.0 / TIME_SCALE)  # twelve simulated seconds without a center: the agents go on
        procs["center"] = _spawn(["center", "--resume", MISSION, "--data-dir", str(tmp_path)],
                                 logs / "center-resumed.log")
        resumed = procs["center"]
        deadline = time.monotonic() + 240
        while resumed.poll() is None and time.monotonic() < deadline:
            time.sleep(0.5)
        text = (logs / "center-resumed.log").read_text(errors="replace")
        assert resumed.returncode == 0, text[-3000:]
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        for proc in procs.values():
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)

    assert f"resumed mission {MISSION}: 3 robots, {before} scans replayed" in text, text[-2000:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["terminated"], metrics["end_reason"]
    assert metrics["resumed"]["scans_replayed"] == before
    lost = {r["id"]: r["lost"] for r in metrics["robots"]}
    assert lost == {"r0": False, "r1": False, "r2": True}
    assert metrics["messages"]["scans_missing"] == 0
    after = _stored_scans(out)
    assert after > before
    store = MissionStore.open_readonly(out)
    late = {r: n for r, n in store.db.execute(
        "SELECT robot, COUNT(*) FROM scans WHERE sim_time BETWEEN ? AND ? GROUP BY robot", (down_from, down_from + 10))}
    store.close()
    # scans taken while the center was down reached the resumed center (and scans_missing above: none lost);
    # not every robot need have taken one: a robot whose path ran out in those seconds cannot get another task
    # without the center, and an idle robot scans nothing (a loaded CI run had r0 idle there)
    assert sum(late.values()) > 0 and set(late) <= {"r0", "r1"}, f"scans buffered while the center was down: {late}"
    for robot in ("r0", "r1"):
        log = (logs / f"agent-{robot}.log").read_text()
        assert "center unreachable" in log and "buffer flushed" in log and "Traceback" not in log, log[-2000:]
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    finished = [e["task"] for e in events if e["type"] in ("task_done", "task_failed")]
    assert len(finished) == len(set(finished)), "a task was done twice"
    assert any(e["type"] == "robot_lost" and e["robot"] == "r2" for e in events)
    print(f"\nresilience: stored before kill {before}, replayed {metrics['resumed']['scans_replayed']} in "
          f"{metrics['resumed']['replay_s']:.1f} s, stored at the end {after}, T-C {metrics['t_c_min']:.2f} min, "
          f"scans buffered in the outage {late}")
