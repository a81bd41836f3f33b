"""Every message through the msgpack codec, and bad bytes turned into one typed error."""

from __future__ import annotations

import math

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import protocol as p

POSE = p.Pose2D(x=1.5, y=-2.0, theta=0.3)
INTR = p.Intrinsics(fx=120.0, fy=120.0, cx=79.5, cy=59.5, width=160, height=120)


def _messages() -> list[p.Message]:
    rng = np.random.default_rng(0)
    return [
        p.RobotStatus(mission_id="m", robot_id="r0", seq=3, sim_time=12.5, pose=POSE, mode=p.Mode.EXPLORER,
                      state=p.RobotState.MOVING, path_revision=2, task_index=1, failed_task_ids=["t3"],
                      distance_m=4.2, busy_s=10.0, idle_s=2.5, mode_switches=1, battery=0.9),
        p.TaskPath(mission_id="m", robot_id="r0", revision=7, sim_time=3.0, tasks=[
            p.Task(id="t1", kind=p.TaskKind.TURNAROUND, x=0, y=0, theta=0),
            p.Task(id="t2", kind=p.TaskKind.EXPLORATION, x=1, y=2, theta=1.0, route=[(0.0, 0.0), (1.0, 2.0)],
                   theta_tolerance=0.4),
            p.Task(id="t3", kind=p.TaskKind.RECONSTRUCTION, x=1, y=2, theta=1.0, z=0.8, phi=-0.4,
                   target_instance=5, viewpoint=(1.5, 2.2, 0.8, 1.0, -0.4), target=(2.0, 2.5, 0.5),
                   views=[(1.5, 2.2, 0.8, 1.0, -0.4), (1.6, 2.1, 0.8, 1.2, -0.4)]),
        ]),
        p.LidarScan(mission_id="m", robot_id="r1", seq=9, sim_time=1.0, pose=POSE,
                    angles=np.linspace(-math.pi, math.pi, 360, dtype=np.float32),
                    ranges=np.where(rng.random(360) < 0.1, np.inf, rng.random(360) * 5).astype(np.float32),
                    max_range=10.0),
        p.DepthFrame(mission_id="m", robot_id="r1", seq=10, sim_time=1.1, sensor="head", pose=POSE,
                     camera_pose=np.eye(4).tolist(), intrinsics=INTR,
                     depth=rng.integers(0, 5000, (120, 160)).astype(np.uint16),
                     instance=rng.integers(-1, 20, (120, 160)).astype(np.int32), task_id="t2",
                     instance_categories={3: "chair", 7: "table"}),
        p.MissionSummary(mission_id="m", state="running", sim_time=5.0,
                         robots=[p.RobotSummary(id="r0", path_revision=1, tasks_total=4, tasks_done=2)]),
    ]


def _equal(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    return a == b


@pytest.mark.parametrize("message", _messages(), ids=lambda m: type(m).__name__)
def test_round_trip(message: p.Message) -> None:
    decoded = p.decode(p.encode(message))
    assert type(decoded) is type(message)
    assert _equal(decoded.model_dump(), message.model_dump())


def test_scan_decoder_accepts_both_scan_kinds_only() -> None:
    msgs = _messages()
    assert isinstance(p.decode_scan(p.encode(msgs[2])), p.LidarScan)
    assert isinstance(p.decode_scan(p.encode(msgs[3])), p.DepthFrame)
    with pytest.raises(p.ProtocolError) as err:
        p.decode_scan(p.encode(msgs[0]))
    assert err.value.reason == "schema"


def test_depth_is_compressed() -> None:
    frame = p.DepthFrame(mission_id="m", robot_id="r", seq=0, sim_time=0, sensor="head", pose=POSE,
                         camera_pose=np.eye(4).tolist(), intrinsics=INTR,
                         depth=np.full((120, 160), 1500, np.uint16))
    assert len(p.encode(frame)) < 120 * 160 * 2 / 10


def test_wrong_version_is_refused() -> None:
    raw = msgpack.unpackb(p.encode(_messages()[0]))
    raw["v"] = p.PROTOCOL_VERSION + 1
    with pytest.raises(p.ProtocolError) as err:
        p.decode(msgpack.packb(raw), key="asyncscan/m/robot/r0/status")
    assert err.value.reason == "version" and err.value.key == "asyncscan/m/robot/r0/status"


@pytest.mark.parametrize("field,value", [("x", float("nan")), ("y", float("inf")), ("theta", "north")])
def test_bad_pose_is_refused(field: str, value: object) -> None:
    raw = msgpack.unpackb(p.encode(_messages()[0]))
    raw["pose"][field] = value
    with pytest.raises(p.ProtocolError) as err:
        p.decode(msgpack.packb(raw), p.RobotStatus)
    assert err.value.reason == "schema"


@pytest.mark.parametrize(("task", "field", "value"), [
    *((1, "theta_tolerance", v) for v in (-0.1, 3.5, float("nan"), "wide")),
    # a reconstruction task's hand-camera views: 1 to 16 finite 5-DOF poses, the viewpoint first, never none
    *((2, "views", v) for v in ([], [[1.5, 2.2, 0.8, 1.0, -0.4]] * 17, [[1.5, 2.2, 0.8, float("nan"), -0.4]],
                               [[1.5, 2.2, 0.8]], "views", None, [[1.6, 2.1, 0.8, 1.2, -0.4]])),
    # nor its viewpoint or target; and no other kind of task names views
    (2, "viewpoint", None), (2, "target", None),
    *((t, "views", [[1.0, 2.0, 0.8, 1.0, -0.4]]) for t in (0, 1)),
])
def test_bad_task_field_is_refused(task: int, field: str, value: object) -> None:
    raw = msgpack.unpackb(p.encode(_messages()[1]))
    raw["tasks"][task][field] = value
    with pytest.raises(p.ProtocolError) as err:
        p.decode(msgpack.packb(raw), p.TaskPath)
    assert err.value.reason == "schema"


def test_wildcard_robot_id_is_refused() -> None:
    raw = msgpack.unpackb(p.encode(_messages()[0]))
    raw["robot_id"] = "r/*"
    with pytest.raises(p.ProtocolError):
        p.decode(msgpack.packb(raw), p.RobotStatus)


def test_mismatched_depth_shape_is_refused() -> None:
    with pytest.raises(ValueError):
        p.DepthFrame(mission_id="m", robot_id="r", seq=0, sim_time=0, sensor="head", pose=POSE,
                     camera_pose=np.eye(4).tolist(), intrinsics=INTR, depth=np.zeros((10, 10), np.uint16))


def test_oversized_payload_is_refused() -> None:
    with pytest.raises(p.ProtocolError) as err:
        p.decode(b"\x00" * (p.MAX_MESSAGE_BYTES + 1))
    assert err.value.reason == "size"


def test_huge_array_header_is_refused_before_allocation() -> None:
    header = msgpack.packb(["<f8", [10**6, 10**6], False])
    payload = {"v": p.PROTOCOL_VERSION, "type": "lidar", "ranges": msgpack.ExtType(1, header)}
    with pytest.raises(p.ProtocolError) as err:
        p.decode(msgpack.packb(payload))
    assert err.value.reason == "size"


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=512))
def test_garbage_raises_only_protocol_error(data: bytes) -> None:
    try:
        p.decode(data)
    except p.ProtocolError:
        pass


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.sampled_from(["v", "type", "robot_id", "pose", "seq", "sim_time", "mode"]),
                       st.one_of(st.integers(-2**40, 2**40), st.text(max_size=8), st.floats(), st.none(),
                                 st.lists(st.integers(-2**40, 2**40), max_size=3)), max_size=7))
def test_wrong_types_raise_only_protocol_error(obj: dict) -> None:
    try:
        p.decode(msgpack.packb(obj))
    except p.ProtocolError:
        pass
