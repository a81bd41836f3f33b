"""Bad input on every key is dropped, counted by reason and never changes what was received."""

from __future__ import annotations

import msgpack
import numpy as np

from center.core.mission import MissionState
from protocol import PROTOCOL_VERSION, Mode, Pose2D, RobotState, RobotStatus, encode, keys


def _flood(bus, mission: str = "m") -> int:
    """Publish one of every kind of bad message on every robot key; returns how many."""
    pub = bus.endpoint()
    good = RobotStatus(mission_id=mission, robot_id="r0", seq=10**6, sim_time=1.0,
                       pose=Pose2D(x=0, y=0, theta=0), mode=Mode.EXPLORER, state=RobotState.IDLE)
    raw = msgpack.unpackb(encode(good))
    wrong_version = msgpack.packb({**raw, "v": PROTOCOL_VERSION + 7})
    nan_pose = msgpack.packb({**raw, "pose": {"x": float("nan"), "y": 0.0, "theta": 0.0}})
    huge = msgpack.packb({**raw, "failed_task_ids": ["x"] * 100_000})
    impostor = encode(good)  # r0's status published under r1's key
    bad = [b"", b"\xc1\xc1garbage", b"\x93\x01\x02", wrong_version, nan_pose, huge, np.zeros(10).tobytes()]
    sent = 0
    for leaf in ("status", "scan"):
        for payload in bad:
            pub.publish(f"asyncscan/{mission}/robot/r1/{leaf}", payload)
            sent += 1
    pub.publish(keys.robot_status(mission, "r1"), impostor)
    pub.publish(keys.robot_scan(mission, "ghost"), encode(good.model_copy(update={"robot_id": "ghost"})))
    return sent + 2


def test_bad_messages_are_counted_and_harmless(mini_mission) -> None:
    mm = mini_mission(robots=2)
    mm.step(30)
    before = {rid: (r.x, r.y, r.last_seq, len(r.path)) for rid, r in mm.core.robots.items()}
    scans_before = mm.core.counters.scans
    sent = _flood(mm.bus)
    mm.service.pump()
    c = mm.core.counters
    assert c.rejected == sent
    for reason in ("msgpack", "version", "schema", "key"):
        assert c.rejected_by_reason[reason] > 0, reason
    after = {rid: (r.x, r.y, r.last_seq, len(r.path)) for rid, r in mm.core.robots.items()}
    assert after == before and c.scans == scans_before
    mm.run_until_done(900)
    assert mm.core.state is MissionState.FINISHED


def test_scan_from_unknown_robot_is_rejected(mini_mission) -> None:
    mm = mini_mission(robots=1)
    mm.step(5)
    from protocol import LidarScan

    scan = LidarScan(mission_id="m", robot_id="stranger", seq=1, sim_time=1.0, pose=Pose2D(x=0, y=0, theta=0),
                     angles=np.zeros(4, np.float32), ranges=np.ones(4, np.float32), max_range=5.0)
    mm.bus.endpoint().publish(keys.robot_scan("m", "stranger"), encode(scan))
    mm.service.pump()
    assert mm.core.counters.rejected_by_reason["unknown_robot"] == 1
    assert "stranger" not in mm.core.robots


def test_state_queryable_answers_the_summary(mini_mission) -> None:
    from protocol import MissionSummary, decode

    mm = mini_mission(robots=2)
    mm.step(10)
    replies = mm.bus.endpoint().query(keys.center_state("m"))
    summary = decode(replies[0], MissionSummary)
    assert summary.state == "running" and sorted(r.id for r in summary.robots) == ["r0", "r1"]


def test_liveliness_loss_marks_robot_lost(mini_mission) -> None:
    mm = mini_mission(robots=2)
    mm.step(10)
    mm.nodes[1].close()  # drops its liveliness token
    mm.nodes.pop(1)
    grace = mm.core.params.liveliness_grace_s
    mm.step(int(grace / mm.dt) - 2)
    assert not mm.core.robots["r1"].lost  # a token may blink (a router restart): lost only once it stays away
    mm.step(4)
    assert mm.core.robots["r1"].lost


def test_a_scan_the_maps_cannot_fuse_is_rejected_not_received(mini_mission, monkeypatch) -> None:
    """A bug in the map code counts the scan once, as rejected ("internal"), and the center goes on."""
    mm = mini_mission(robots=1)
    mm.step(5)
    from protocol import LidarScan

    c = mm.core.counters
    received, scans = c.received, c.scans

    def broken(*_args, **_kw):
        raise FloatingPointError("map code failed")

    monkeypatch.setattr(mm.core.map, "integrate_lidar", broken)
    scan = LidarScan(mission_id="m", robot_id="r0", seq=10**5, sim_time=1.0, pose=Pose2D(x=1, y=1, theta=0),
                     angles=np.zeros(4, np.float32), ranges=np.ones(4, np.float32), max_range=5.0)
    mm.bus.endpoint().publish(keys.robot_scan("m", "r0"), encode(scan))
    mm.service.pump()
    assert c.rejected_by_reason["internal"] == 1
    assert (c.received, c.scans) == (received, scans)
    monkeypatch.undo()
    mm.step(20)  # the center goes on fusing the robot's scans
    assert c.scans > scans
