"""``asyncscan run``: a center and four agents as separate processes over real Zenoh on loopback.

While it runs the test reads ``/mission`` over HTTP and throws bad messages at every key from its own
Zenoh session; the mission must still finish, with the bad messages counted. A lockstep run of the same
scene and seed must give the same order of magnitude of every figure.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import httpx
import msgpack
import pytest

from protocol import PROTOCOL_VERSION, Mode, Pose2D, RobotState, RobotStatus, encode, keys
from protocol.transport import ZenohOptions, ZenohTransport

from .conftest import LIGHT_CONFIG

pytestmark = pytest.mark.slow

def _bad_messages(mission: str) -> list[tuple[str, bytes]]:
    good = RobotStatus(mission_id=mission, robot_id="r0", seq=1, sim_time=0.0, pose=Pose2D(x=0, y=0, theta=0),
                       mode=Mode.EXPLORER, state=RobotState.IDLE)
    raw = msgpack.unpackb(encode(good))
    wrong_version = msgpack.packb({**raw, "v": PROTOCOL_VERSION + 1})
    nan_pose = msgpack.packb({**raw, "pose": {"x": float("nan"), "y": 0.0, "theta": 0.0}})
    ghost = encode(good.model_copy(update={"robot_id": "ghost"}))
    out = []
    for robot in ("r0", "r1", "ghost"):
        for leaf in ("status", "scan", "path"):
            key = f"asyncscan/{mission}/robot/{robot}/{leaf}"
            out += [(key, b"\xc1garbage"), (key, wrong_version), (key, nan_pose), (key, b"")]
    out.append((keys.robot_status(mission, "ghost"), ghost))  # a robot not on the roster
    out.append((keys.robot_status(mission, "r1"), encode(good)))  # r0's status under r1's key
    return out


def test_distributed_mission_with_bad_input(distributed_mission, tmp_path: Path) -> None:
    run = distributed_mission(robots=4, scene_size="small", seed=1, time_scale=6.0)
    mission = run.mission_id
    url = f"{run.api_url}/mission"
    proc = run.proc
    views = []
    objects: list[dict] = []  # GET /objects while the mission ran (the last non-empty answer)
    bad_sent = 0
    attacker = None
    try:
        deadline = time.monotonic() + 420
        while proc.poll() is None and time.monotonic() < deadline:
            try:
                view = httpx.get(url, timeout=2.0).json()
            except httpx.HTTPError:
                time.sleep(0.5)
                continue
            views.append(view)
            if view["state"] == "running" and view["sim_time_s"] > 60:
                try:
                    objects = httpx.get(f"{run.api_url}/objects", timeout=2.0).json() or objects
                except httpx.HTTPError:
                    pass
            if attacker is None and len(view["robots"]) == 4:
                attacker = ZenohTransport(ZenohOptions(connect=(f"tcp/127.0.0.1:{run.zenoh_port}",)))
                time.sleep(1.0)
                for key, payload in _bad_messages(mission):
                    attacker.publish(key, payload)
                    bad_sent += 1
                token = attacker.declare_liveliness(keys.robot_alive(mission, "ghost"))
            time.sleep(1.0)
        proc.wait(timeout=60)
    finally:
        if attacker is not None:
            token.close()
            attacker.close()
    assert proc.returncode == 0, run.log()[-3000:]
    running = [v for v in views if v["state"] == "running"]
    assert len(running) >= 3, "the API was not readable while the mission ran"
    assert running[-1]["sim_time_s"] > running[0]["sim_time_s"]
    assert {r["id"] for r in running[-1]["robots"]} == {"r0", "r1", "r2", "r3"}
    metrics = json.loads((tmp_path / mission / "metrics.json").read_text())
    assert metrics["terminated"] and metrics["mode"] == "distributed"
    assert set(metrics["center_stalls"]) == {"count", "seconds"}
    assert metrics["explored_fraction"] >= 0.9
    rejected = metrics["messages"]["rejected_by_reason"]
    for reason in ("msgpack", "version", "schema", "unknown_robot", "key"):
        assert rejected.get(reason, 0) > 0, (reason, rejected)
    center_bad = bad_sent - 3 * 4  # the path keys go to the agents, not to the center
    assert metrics["messages"]["rejected"] >= center_bad
    assert (tmp_path / mission / "map.png").is_file() and (tmp_path / mission / "events.jsonl").is_file()
    # the reconstruction's outputs (issue 3): the fused scene mesh, one cloud per object, O-Comp and O-RMS per
    # object and averaged; GET /objects listed the objects with their completeness and tasks while it ran
    assert (tmp_path / mission / "scene.ply").stat().st_size > 10_000
    plys = sorted(p.name for p in (tmp_path / mission / "objects").glob("*.ply"))
    assert plys and all(name.split("-", 1)[0].isdigit() for name in plys)
    per_object = metrics["objects"]
    assert per_object and all({"instance", "category", "o_comp", "o_rms"} <= set(o) for o in per_object)
    assert 0.0 < metrics["o_comp"] <= 100.0 and metrics["o_rms"] > 0.0
    assert objects and {"instance", "category", "points", "completeness", "tasks", "status",
                        "viewpoint_candidates", "viewpoint_rejections"} <= set(objects[0])
    assert any(o["completeness"] is not None for o in objects)
    for agent_log in ("agent-r0.log", "agent-r1.log"):
        log = (tmp_path / mission / "logs" / agent_log).read_text()
        assert "dropped bad path message" in log and "Traceback" not in log

    # the same scene and seed in lockstep: the same order of magnitude of every figure
    import tomllib

    from sim_agents.lockstep import LockstepConfig, run_lockstep
    from sim_agents.scenes import Scene

    sim = tomllib.loads(LIGHT_CONFIG)["sim"]
    lock = run_lockstep(Scene.load(tmp_path / mission / "scene"), LockstepConfig(robots=4, seed=1, sim=sim),
                        "ls").metrics
    for key in ("t_c_min", "d_c_m", "o_comp"):
        ratio = metrics[key] / lock[key]
        assert 0.2 < ratio < 5.0, (key, metrics[key], lock[key])
    assert lock["explored_fraction"] >= 0.95
