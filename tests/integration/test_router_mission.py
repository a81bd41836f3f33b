"""A mission through ``asyncscan router``: the center and two agents are Zenoh clients of it, no zenohd.

Every process is a real subprocess on pinned loopback ports, as a deployment without zenohd runs it: the
router first, then the center (``--mode client``), then two agents with ``--robot-id auto`` (the scheme
the compose file's replicas use), which must claim ``r0`` and ``r1``. The mission must end by itself,
and SIGINT must stop the router cleanly.

Midway the center is frozen (SIGSTOP) for longer than Zenoh's lease, as a hung center host: the agents
must keep working (their status heartbeats keep reaching the router, poses changing), notice that the
center is gone, buffer their scans and flush them once it is back (SIGCONT), and lose none.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from protocol import RobotStatus, decode
from protocol.transport import ZenohOptions, ZenohTransport
from sim_agents.evaluation import reachable_free_area
from sim_agents.scenes import two_room_scene

from .conftest import LIGHT_CONFIG, free_port

pytestmark = pytest.mark.slow

FREEZE_S = 14.0
"""Longer than Zenoh's default lease (10 s): the router closes the frozen center's session."""
PY = [sys.executable, "-m", "asyncscan"]


def _wait_for_line(proc: subprocess.Popen[str], needle: str, timeout_s: float) -> str:
    """Read stdout until a line contains ``needle`` (the router prints where it listens)."""
    deadline = time.monotonic() + timeout_s
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if needle in line:
            return line
        if not line and proc.poll() is not None:
            break
    raise AssertionError(f"{needle!r} not printed by {proc.args}")


def _stop(proc: subprocess.Popen[str], timeout_s: float = 15.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        return proc.wait()


def _why_not_finished(out: Path, center_log: str) -> str:
    """What a failed run leaves to go on: the end reason, the mission's control events, the log's tail."""
    lines = [f"center log tail: {center_log[-2000:]!r}"]
    metrics = out / "metrics.json"
    if metrics.exists():
        m = json.loads(metrics.read_text())
        lines.append(f"end: {m.get('state')} {m.get('end_reason')!r}, T-C {m.get('t_c_min')} min, "
                     f"explored {m.get('explored_fraction')}")
    events = out / "events.jsonl"
    if events.exists():
        kinds = ("mission_", "robot_lost", "robot_back", "robot_joined", "liveliness")
        lines += [line[:200] for line in events.read_text().splitlines()
                  if any(f'"type": "{k}' in line for k in kinds)][-30:]
    return "\n".join(lines)


@pytest.fixture
def two_room_dir(tmp_path: Path) -> Path:
    """The tiny two-room scene on disk, with its reachable free area for the explored figure."""
    scene = two_room_scene(samples_per_object=200)
    scene.save(tmp_path / "scene")
    reachable_free_area(scene).save(tmp_path / "ground_truth.npz")
    return tmp_path / "scene"


def test_mission_through_the_python_router(tmp_path: Path, two_room_dir: Path) -> None:
    zport, aport = free_port(), free_port()
    endpoint = f"tcp/127.0.0.1:{zport}"
    mission = "routed"
    config = tmp_path / "light.toml"
    config.write_text(LIGHT_CONFIG)
    # the paper's exploration score: with the view gain the two-room mission can end before the freeze below
    center_config = tmp_path / "center.toml"
    center_config.write_text("[exploration]\nw_gain = 0.0\n")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    popen = {"env": env, "start_new_session": True, "text": True}
    router = subprocess.Popen([*PY, "router", "--listen", endpoint], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, **popen)
    procs: list[subprocess.Popen[str]] = []
    try:
        line = _wait_for_line(router, "listening on", 30)
        assert endpoint in line, line
        epoch = time.time() + 3.0
        common = ["--mode", "client", "--connect", endpoint, "--time-scale", "6", "--epoch", repr(epoch)]
        center = subprocess.Popen(
            [*PY, "center", "--mission-id", mission, *common, "--api-port", str(aport), "--data-dir", str(tmp_path),
             "--expected-robots", "2", "--robot-ids", "r0,r1", "--max-sim-minutes", "15",
             "--ground-truth", str(tmp_path / "ground_truth.npz"), "--config", str(center_config)],
            stdout=open(tmp_path / "center.log", "w"), stderr=subprocess.STDOUT, **popen)  # noqa: SIM115
        procs.append(center)
        for i in range(2):
            procs.append(subprocess.Popen(
                [*PY, "agent", "--robot-id", "auto", "--mission-id", mission, *common, "--scene", str(two_room_dir),
                 "--seed", "1", "--config", str(config)],
                stdout=open(tmp_path / f"agent{i}.log", "w"), stderr=subprocess.STDOUT, **popen))  # noqa: SIM115
        watcher = ZenohTransport(ZenohOptions(mode="client", connect=(endpoint,)))
        heard: list[tuple[float, str, float, float, float, str]] = []  # wall time, robot, x, y, theta, state
        lock = threading.Lock()

        def on_status(_key: str, payload: bytes) -> None:
            st = decode(payload, RobotStatus)
            with lock:
                heard.append((time.monotonic(), st.robot_id, st.pose.x, st.pose.y, st.pose.theta, st.state.value))

        sub = watcher.subscribe(f"asyncscan/{mission}/robot/*/status", on_status)
        time.sleep(max(0.0, epoch - time.time()) + 12.0)  # the robots are out exploring
        assert center.poll() is None, (tmp_path / "center.log").read_text()[-3000:]
        os.kill(center.pid, signal.SIGSTOP)
        frozen_at = time.monotonic()
        time.sleep(FREEZE_S)
        os.kill(center.pid, signal.SIGCONT)
        thawed_at = time.monotonic()
        center.wait(timeout=180)
        sub.close()
        watcher.close()
    finally:
        for p in procs[1:] + procs[:1]:
            if p.poll() is None:
                os.kill(p.pid, signal.SIGCONT)
            _stop(p)
        router_rc = _stop(router)
    center_log = (tmp_path / "center.log").read_text()
    assert center.returncode == 0, _why_not_finished(tmp_path / mission, center_log)
    metrics = json.loads((tmp_path / mission / "metrics.json").read_text())
    assert metrics["terminated"], metrics.get("end_reason")
    assert metrics["explored_fraction"] >= 0.9
    assert {r["id"] for r in metrics["robots"]} == {"r0", "r1"}
    claimed = sorted(line.split()[-1] for i in range(2)
                     for line in (tmp_path / f"agent{i}.log").read_text().splitlines() if "claimed robot id" in line)
    assert claimed == ["r0", "r1"]
    assert router_rc == 0
    assert "Traceback" not in center_log
    # while the center was frozen each agent kept running: heartbeats every few seconds, and a robot that
    # reported driving (or turning) then did (one that had finished its path stays idle: the center is away)
    with lock:
        during = [h for h in heard if frozen_at + 1.0 < h[0] < thawed_at]
    for rid in ("r0", "r1"):
        times = [frozen_at + 1.0] + [h[0] for h in during if h[1] == rid] + [thawed_at]
        assert max(b - a for a, b in zip(times, times[1:], strict=False)) < 4.0, (rid, times)
        mine = [h for h in during if h[1] == rid]
        if sum(h[5] == "moving" for h in mine) >= 2:
            poses = {(round(h[2], 2), round(h[3], 2), round(h[4], 2)) for h in mine}
            assert len(poses) > 1, (rid, "reported moving while the center was frozen but never moved", mine)
    # ... buffered what the center could not take, flushed it when it was back, and lost nothing
    logs = [(tmp_path / f"agent{i}.log").read_text() for i in range(2)]
    assert any("center unreachable" in text for text in logs), logs[0][-2000:]
    for text in logs:
        summary = [line for line in text.splitlines() if "link summary" in line]
        assert summary and "dropped=0" in summary[-1] and "still_buffered=0" in summary[-1], summary
    assert metrics["messages"]["rejected"] == 0 and metrics["messages"]["scans_missing"] == 0
