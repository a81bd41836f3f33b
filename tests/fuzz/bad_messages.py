"""Hypothesis strategies of bad messages for every key the center subscribes to.

Each strategy yields a ``Bad``: the subscription it is delivered to, the key it arrives on, the bytes,
and the rejection reasons that would be a *clear* error for it. Every value is invalid by construction
(the tests fail if one is accepted), so each draw must be refused and counted exactly once:

* garbage bytes and random msgpack values (reasons ``msgpack``, ``schema``, ``version``);
* a valid message of a known robot with one field broken: wrong protocol version, a required field
  missing, an unknown field, a wrong type, NaN/inf in a pose or a matrix, a bad enum value, an array
  with NaN/inf, the wrong dtype/ndim/length, forged array headers (huge shapes, unknown dtypes, zlib
  bombs, byte counts that do not add up);
* identity attacks: another robot's message under one's own key, robots not on the roster, another
  mission's id, wildcard and other illegal characters in the robot id of the key or of the body.

The base messages are what a real agent sends (built with the protocol models, then encoded).
"""

from __future__ import annotations

import math
import re
import zlib
from dataclasses import dataclass
from typing import Any

import msgpack
import numpy as np
from hypothesis import strategies as st

from protocol import (
    PROTOCOL_VERSION,
    DepthFrame,
    Intrinsics,
    LidarScan,
    Mode,
    Pose2D,
    RobotState,
    RobotStatus,
    encode,
)
from protocol.keys import ID_PATTERN

from .mission_state import MISSION, ROBOTS

NAN, INF = float("nan"), float("inf")
_ID_RE = re.compile(f"^{ID_PATTERN}$")
_OUR_ROBOT_KEY = re.compile(f"^asyncscan/{MISSION}/robot/{ID_PATTERN}/[^/]+$")
SCHEMA = frozenset({"schema"})
GARBAGE = frozenset({"msgpack", "schema", "version"})
FORGED = frozenset({"msgpack", "size", "schema"})


@dataclass(frozen=True, repr=False)
class Bad:
    """One bad message: delivered to the ``leaf`` subscription on ``key``; ``reasons`` are acceptable."""

    leaf: str
    key: str
    payload: bytes
    reasons: frozenset[str]
    kind: str

    def __repr__(self) -> str:  # short: hypothesis prints failing examples, payloads can be megabytes
        body = self.payload if len(self.payload) <= 200 else self.payload[:200] + b"..."
        return f"Bad({self.kind}, {self.key!r}, {len(self.payload)} B: {body!r}, {sorted(self.reasons)})"


def robot_key(robot: str, leaf: str, mission: str = MISSION) -> str:
    return f"asyncscan/{mission}/robot/{robot}/{leaf}"


# ---------------------------------------------------------------- valid messages of the known robots

def _pose() -> Pose2D:
    return Pose2D(x=1.0, y=2.0, theta=0.5)


def valid_status(robot: str, seq: int = 10**9, sim_time: float = 1.0) -> RobotStatus:
    return RobotStatus(mission_id=MISSION, robot_id=robot, seq=seq, sim_time=sim_time, pose=_pose(),
                       mode=Mode.EXPLORER, state=RobotState.MOVING, failed_task_ids=["t1"], battery=0.5)


def valid_lidar(robot: str) -> LidarScan:
    n = 16
    return LidarScan(mission_id=MISSION, robot_id=robot, seq=10**9, sim_time=1.0, pose=_pose(),
                     angles=np.linspace(-math.pi, math.pi, n, dtype=np.float32),
                     ranges=np.full(n, 2.0, np.float32), max_range=5.0)


def valid_depth(robot: str) -> DepthFrame:
    h, w = 6, 8
    return DepthFrame(mission_id=MISSION, robot_id=robot, seq=10**9, sim_time=1.0, sensor="hand", pose=_pose(),
                      camera_pose=np.eye(4).tolist(), intrinsics=Intrinsics(fx=50, fy=50, cx=4, cy=3, width=w, height=h),
                      depth=np.full((h, w), 1500, np.uint16), instance=np.ones((h, w), np.int32),
                      instance_categories={1: "chair"}, task_id="t1")


def wire(message: Any) -> dict[str, Any]:
    """A message as the msgpack map it travels as (arrays stay ``ExtType``), for mutating."""
    obj = msgpack.unpackb(encode(message), raw=False, strict_map_key=False)
    assert isinstance(obj, dict)
    return obj


def pack(obj: Any) -> bytes:
    return msgpack.packb(obj, use_bin_type=True)


BASES: dict[str, dict[str, dict[str, Any]]] = {
    robot: {"status": wire(valid_status(robot)), "lidar": wire(valid_lidar(robot)), "depth": wire(valid_depth(robot))}
    for robot in ROBOTS
}
LEAF = {"status": "status", "lidar": "scan", "depth": "scan"}
MODELS = {"status": RobotStatus, "lidar": LidarScan, "depth": DepthFrame}


# ---------------------------------------------------------------- arrays on the wire

def ext(dtype: str, shape: Any, body: bytes, compressed: bool = False, code: int = 1) -> msgpack.ExtType:
    """An array ext exactly as the codec lays it out (header then body), with any header we like."""
    return msgpack.ExtType(code, pack([dtype, shape, compressed]) + body)


def ext_of(arr: np.ndarray) -> msgpack.ExtType:
    arr = np.ascontiguousarray(arr)
    return ext(arr.dtype.str, list(arr.shape), arr.tobytes())


forged_arrays = st.one_of(
    st.builds(lambda c, b: msgpack.ExtType(c, b), st.integers(2, 127), st.binary(max_size=32)),  # unknown ext
    st.builds(lambda b: msgpack.ExtType(1, b), st.binary(max_size=64)),  # garbage header
    st.builds(lambda d: ext(d, [4], b"\0" * 16),
              st.sampled_from(["<c16", ">f4", ">u2", "|O", "<U4", "|V8", "<f2", "float32", "", "<f4\0"])),
    st.builds(lambda s: ext("<f4", s, b""),
              st.sampled_from([[-1], "4", [1.5], [1, 1, 1, 1, 1], None, [[2]], {"a": 1}])),
    st.builds(lambda s: ext("<f4", s, b"\0" * 16),  # huge claims: refused before any allocation
              st.sampled_from([[10**7], [2**32, 2**32], [4_000_001], [2**62, 4], [65536, 65536]])),
    st.tuples(st.integers(0, 64), st.integers(0, 300)).filter(lambda t: t[1] != 4 * t[0])
    .map(lambda t: ext("<f4", [t[0]], b"\0" * t[1])),  # byte count does not match the shape
    st.builds(lambda b: ext("<f4", [16], b, compressed=True), st.binary(max_size=64)),  # not zlib
    st.just(ext("<f4", [16], zlib.compress(b"\0" * 10_000_000), compressed=True)),  # zlib bomb
)


# ---------------------------------------------------------------- bad values per field

def _not_id(s: Any) -> bool:
    return not (isinstance(s, str) and _ID_RE.match(s))


ILLEGAL_IDS = ["", "*", "**", "r0*", "$*", "r$*", "r?", "r#", "a b", "é", "r0/x", "..", "x" * 65, "r0\n", "r\0"]
bad_id_text = st.one_of(st.sampled_from(ILLEGAL_IDS), st.text(max_size=70).filter(_not_id))
bad_id = st.one_of(bad_id_text, st.sampled_from([None, 5, [], {}]))
non_finite = st.sampled_from([NAN, INF, -INF])
wrong_scalar = st.sampled_from(["abc", "", None, [], {}, [1, 2], {"x": 1}])
bad_float = st.one_of(non_finite, wrong_scalar)
bad_nonneg_float = st.one_of(bad_float, st.floats(max_value=-1e-6, allow_nan=False, allow_infinity=False))
bad_nonneg_int = st.one_of(st.integers(-(2**63), -1), st.sampled_from(["abc", None, [], {}, 1.5, -0.5, NAN, INF]))
pose_keys = st.sampled_from(["x", "y", "theta"])
bad_pose = st.one_of(
    st.sampled_from(["here", 5, None, [], [1.0, 2.0, 0.5], {"x": 1.0}]),
    st.builds(lambda k, v: {**{"x": 1.0, "y": 2.0, "theta": 0.5}, k: v}, pose_keys, bad_float),
    st.builds(lambda v: {"x": 1.0, "y": 2.0, "theta": 0.5, "z": v}, st.floats(allow_nan=False)),  # unknown key
)


def bad_enum(values: list[str]) -> st.SearchStrategy[Any]:
    return st.one_of(st.text(max_size=12).filter(lambda s: s not in values), st.sampled_from([None, 3, [], "EXPLORER"]))


def bad_float_array(finite: bool) -> st.SearchStrategy[Any]:
    """Anything but a 1-D float32 array of length 16 (with inf refused too when ``finite``)."""
    broken = [NAN, INF] if finite else [NAN]
    return st.one_of(
        forged_arrays,
        st.builds(lambda v, i: ext_of(np.where(np.arange(16) == i, v, 1.0).astype(np.float32)),
                  st.sampled_from(broken), st.integers(0, 15)),
        st.builds(lambda n: ext_of(np.ones(n, np.float32)), st.integers(0, 40).filter(lambda n: n != 16)),
        st.just(ext_of(np.ones((4, 4), np.float32))),
        st.just(ext_of(np.ones(16, np.float64)[:, None])),
        st.sampled_from(["a string", None, 5, [["x"]], ["a", "b"], {"0": 1.0}]),
    )


too_many_beams = st.integers(8193, 40_000).map(lambda n: (ext_of(np.zeros(n, np.float32)), ext_of(np.ones(n, np.float32))))

FIELDS: dict[str, dict[str, st.SearchStrategy[Any]]] = {
    "status": {
        "seq": bad_nonneg_int, "sim_time": bad_nonneg_float, "pose": bad_pose,
        "mode": bad_enum([m.value for m in Mode]), "state": bad_enum([s.value for s in RobotState]),
        "path_revision": st.one_of(st.integers(-(2**63), -2), st.sampled_from(["x", 1.5, None])),
        "task_index": bad_nonneg_int,
        "failed_task_ids": st.sampled_from(["t1", [1, 2], [""], ["x" * 65], ["t"] * 257, [None], {"t": 1}]),
        "distance_m": bad_nonneg_float, "busy_s": bad_nonneg_float, "idle_s": bad_nonneg_float,
        "mode_switches": bad_nonneg_int,
        "battery": st.one_of(non_finite, wrong_scalar.filter(lambda v: v is not None),  # None: no battery
                             st.sampled_from([1.5, -0.1, 2.0])),
        "type": st.sampled_from(["lidar", "depth", "task_path", "mission_summary", "", 1, None]),
    },
    "lidar": {
        "seq": bad_nonneg_int, "sim_time": bad_nonneg_float, "pose": bad_pose,
        "angles": bad_float_array(finite=True), "ranges": bad_float_array(finite=False),
        "max_range": st.one_of(bad_float, st.sampled_from([0.0, -1.0, 100.5, 1e9])),
        "type": st.sampled_from(["status", "task_path", "radar", "", 1, None]),
    },
    "depth": {
        "seq": bad_nonneg_int, "sim_time": bad_nonneg_float, "pose": bad_pose,
        "sensor": st.one_of(bad_enum(["head", "hand"])),
        "camera_pose": st.one_of(
            st.sampled_from(["eye", None, [], np.eye(3).tolist(), [[1.0] * 4] * 3, [[1.0, 0.0, 0.0, "x"]] * 4]),
            st.builds(lambda i, v: [[v if 4 * r + c == i else float(r == c) for c in range(4)] for r in range(4)],
                      st.integers(0, 15), non_finite)),
        "intrinsics": st.one_of(
            st.sampled_from([None, "pinhole", [50, 50, 4, 3, 8, 6]]),
            st.builds(lambda k, v: {**{"fx": 50.0, "fy": 50.0, "cx": 4.0, "cy": 3.0, "width": 8, "height": 6}, k: v},
                      st.sampled_from(["fx", "fy", "cx", "cy"]), bad_float),
            st.builds(lambda k, v: {**{"fx": 50.0, "fy": 50.0, "cx": 4.0, "cy": 3.0, "width": 8, "height": 6}, k: v},
                      st.sampled_from(["width", "height"]), st.sampled_from([0, -1, 4097, 7, "w", None, 1.5])),
            st.builds(lambda v: {"fx": v, "fy": 50.0, "cx": 4.0, "cy": 3.0, "width": 8, "height": 6},
                      st.floats(max_value=0.0, allow_nan=False, allow_infinity=False))),
        "depth": st.one_of(
            forged_arrays,
            st.just(ext_of(np.ones((6, 8), np.float32))),
            st.just(ext_of(np.ones((8, 6), np.uint16))),
            st.just(ext_of(np.ones((6, 8, 1), np.uint16))),
            st.just(ext_of(np.ones(48, np.uint16))),
            st.sampled_from([None, "depth", [[1, 2], [3]]])),
        "depth_unit": st.one_of(bad_float, st.sampled_from([0.0, -0.001, 1.5])),
        "max_range": st.one_of(bad_float, st.sampled_from([0.0, 101.0])),
        "instance": st.one_of(
            st.builds(lambda v: ext_of(np.full((6, 8), v, np.int32)),
                      st.one_of(st.integers(32768, 2**31 - 1), st.integers(-(2**31), -2))),
            st.just(ext_of(np.ones((6, 8), np.float32))),
            st.just(ext_of(np.ones((3, 8), np.int32))),
            forged_arrays),
        "instance_categories": st.sampled_from([{"one": "chair"}, {1: "x" * 65}, {1: 5}, "chair", [1],
                                                {i: "c" for i in range(1025)}]),
        "task_id": st.sampled_from(["", "x" * 65, 5, [], {}]),
        "type": st.sampled_from(["status", "lidar", "task_path", "", 1, None]),
    },
}


# ---------------------------------------------------------------- message strategies

def _required(kind: str) -> list[str]:
    return sorted(name for name, f in MODELS[kind].model_fields.items() if f.is_required())


robots = st.sampled_from(ROBOTS)
kinds = st.sampled_from(["status", "lidar", "depth"])


@st.composite
def broken_field(draw: st.DrawFn) -> Bad:
    robot, kind = draw(robots), draw(kinds)
    name = draw(st.sampled_from(sorted(FIELDS[kind])))
    value = draw(FIELDS[kind][name])
    obj = {**BASES[robot][kind], name: value}
    reasons = SCHEMA | FORGED if isinstance(value, msgpack.ExtType) else SCHEMA  # forged headers: msgpack/size
    return Bad(LEAF[kind], robot_key(robot, LEAF[kind]), pack(obj), reasons, f"field:{kind}.{name}")


@st.composite
def too_long_scan(draw: st.DrawFn) -> Bad:
    robot = draw(robots)
    angles, ranges = draw(too_many_beams)
    obj = {**BASES[robot]["lidar"], "angles": angles, "ranges": ranges}
    return Bad("scan", robot_key(robot, "scan"), pack(obj), SCHEMA, "array:too_many_beams")


@st.composite
def missing_or_extra_field(draw: st.DrawFn) -> Bad:
    robot, kind = draw(robots), draw(kinds)
    obj = dict(BASES[robot][kind])
    if draw(st.booleans()):
        del obj[draw(st.sampled_from(_required(kind)))]
        what = "missing"
    else:
        extra = draw(st.text(min_size=1, max_size=12).filter(lambda k: k not in MODELS[kind].model_fields))
        obj[extra] = draw(st.one_of(st.none(), st.integers(-(2**63), 2**64 - 1), st.text(max_size=5)))
        what = "extra"
    return Bad(LEAF[kind], robot_key(robot, LEAF[kind]), pack(obj), SCHEMA, f"field:{what}")


wrong_versions = st.one_of(
    st.integers(-(2**63), 2**64 - 1).filter(lambda v: v != PROTOCOL_VERSION),
    st.sampled_from([None, "1", "v1", 1.5, NAN, [], {}, [1]]),
)


@st.composite
def wrong_version(draw: st.DrawFn) -> Bad:
    robot, kind = draw(robots), draw(kinds)
    obj = dict(BASES[robot][kind])
    if draw(st.integers(0, 4)) == 0:
        del obj["v"]
    else:
        obj["v"] = draw(wrong_versions)
    return Bad(LEAF[kind], robot_key(robot, LEAF[kind]), pack(obj), frozenset({"version"}), "version")


STRANGER = "stranger"
"""Not on the roster: a truncated message of this robot that still parses is refused all the same."""
TRUNCATE_BASES = {"status": encode(valid_status(STRANGER)), "scan": encode(valid_lidar(STRANGER))}


msgpack_values = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-(2**63), 2**64 - 1), st.floats(), st.text(max_size=10),
              st.binary(max_size=10)),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)),
    max_leaves=12,
)


@st.composite
def garbage(draw: st.DrawFn) -> Bad:
    robot, leaf = draw(robots), draw(st.sampled_from(["status", "scan"]))
    choice = draw(st.integers(0, 3))
    if choice == 0:
        payload, kind = draw(st.binary(max_size=300)), "garbage:bytes"
    elif choice == 1:
        payload, kind = pack(draw(msgpack_values)), "garbage:msgpack"
    elif choice == 2:  # right version, nonsense body
        body = draw(st.dictionaries(st.text(max_size=8), msgpack_values, max_size=5))
        payload, kind = pack({**body, "v": PROTOCOL_VERSION}), "garbage:versioned"
    else:  # a valid message cut short, a few bytes put back: of a stranger, in case it still parses
        good = TRUNCATE_BASES[leaf]
        cut = draw(st.integers(0, len(good) - 1))
        tail = draw(st.binary(max_size=min(3, len(good) - cut - 1)))
        return Bad(leaf, robot_key(STRANGER, leaf), good[:cut] + tail, GARBAGE | {"unknown_robot"},
                   "garbage:truncated")
    return Bad(leaf, robot_key(robot, leaf), payload, GARBAGE, kind)


ghost_ids = st.from_regex(r"\A[A-Za-z0-9_\-]{1,64}\Z").filter(lambda r: r not in ROBOTS)


@st.composite
def identity_attack(draw: st.DrawFn) -> Bad:
    """Well-formed messages under the wrong name: impostors, strangers, other missions, wildcards."""
    kind = draw(kinds)
    leaf = LEAF[kind]
    choice = draw(st.integers(0, 4))
    if choice == 0:  # a robot publishing as another robot (body says who it is)
        me, other = draw(st.permutations(ROBOTS))[:2]
        return Bad(leaf, robot_key(other, leaf), pack(BASES[me][kind]), frozenset({"key"}), "id:impostor")
    if choice == 1:  # a robot that is not on the roster, under its own key
        ghost = draw(ghost_ids)
        obj = {**BASES["r0"][kind], "robot_id": ghost}
        return Bad(leaf, robot_key(ghost, leaf), pack(obj), frozenset({"unknown_robot"}), "id:unknown_robot")
    if choice == 2:  # another mission's message under this mission's key
        mission = draw(ghost_ids.filter(lambda m: m != MISSION))
        obj = {**BASES["r0"][kind], "mission_id": mission}
        return Bad(leaf, robot_key("r0", leaf), pack(obj), frozenset({"mission"}), "id:other_mission")
    if choice == 3:  # an illegal robot id (wildcards, separators, unicode) in the key
        chunk = draw(bad_id_text.filter(lambda s: "/" not in s and s != ""))
        return Bad(leaf, robot_key(chunk, leaf), pack(BASES["r0"][kind]), frozenset({"key"}), "id:key_wildcard")
    robot = draw(robots)  # an illegal robot or mission id in the body
    field = draw(st.sampled_from(["robot_id", "mission_id"]))
    obj = {**BASES[robot][kind], field: draw(bad_id)}
    return Bad(leaf, robot_key(robot, leaf), pack(obj), SCHEMA, f"id:body_{field}")


@st.composite
def foreign_key(draw: st.DrawFn) -> Bad:
    """Keys a subscription on ``asyncscan/m/robot/*/<leaf>`` would not match (a handler must still cope)."""
    leaf = draw(st.sampled_from(["status", "scan"]))
    key = draw(st.one_of(
        st.builds(lambda m: robot_key("r0", leaf, m), ghost_ids.filter(lambda m: m != MISSION)),
        st.sampled_from([f"asyncscan/{MISSION}/robot/r0/{leaf}/extra", f"asyncscan/{MISSION}/robot/{leaf}",
                         f"asyncscan/{MISSION}/center/state", "asyncscan", "", "/", "elsewhere/r0/status",
                         f"asyncscan/{MISSION}/robot//{leaf}", f"asyncscan/{MISSION}/robot/**"]),
        st.text(max_size=40),
    ).filter(lambda k: not _OUR_ROBOT_KEY.match(k)))
    payload = pack(BASES["r0"]["status" if leaf == "status" else "lidar"])
    return Bad(leaf, key, payload, frozenset({"key"}), "key:foreign")


bad_messages: st.SearchStrategy[Bad] = st.one_of(
    garbage(), wrong_version(), broken_field(), broken_field(), broken_field(), missing_or_extra_field(),
    identity_attack(), identity_attack(), foreign_key(), too_long_scan(),
)
"""Every kind of bad message, weighted towards broken fields (the largest space)."""


@st.composite
def bad_liveliness(draw: st.DrawFn) -> tuple[str, str]:
    """(key, expected reason) of a liveliness token no robot on the roster holds."""
    if draw(st.booleans()):
        return robot_key(draw(ghost_ids), "alive"), "unknown_robot"
    chunk = draw(bad_id_text.filter(lambda s: "/" not in s and s != ""))
    return robot_key(chunk, "alive"), "key"


def oversized_payloads() -> list[Bad]:
    """Payloads that are refused on size before parsing, or claim huge lengths (a few: they cost memory)."""
    from protocol import MAX_MESSAGE_BYTES

    big = b"\x00" * (MAX_MESSAGE_BYTES + 1)
    huge_list = pack({**BASES["r0"]["status"], "failed_task_ids": ["x"] * 100_000})
    out = [
        Bad("status", robot_key("r0", "status"), big, frozenset({"size"}), "size:over_limit"),
        Bad("scan", robot_key("r1", "scan"), big, frozenset({"size"}), "size:over_limit"),
        Bad("status", robot_key("r0", "status"), huge_list, SCHEMA, "size:huge_list"),
        Bad("scan", robot_key("r0", "scan"), b"\xc6\xff\xff\xff\xff" + b"x" * 10, GARBAGE, "size:bin_claim"),
        Bad("scan", robot_key("r0", "scan"), b"\xdd\xff\xff\xff\xff", GARBAGE, "size:array_claim"),
        Bad("scan", robot_key("r0", "scan"), b"\xdf\xff\xff\xff\xff", GARBAGE, "size:map_claim"),
        Bad("status", robot_key("r0", "status"), b"\x91" * 200_000 + b"\xc0", GARBAGE, "size:deep_nesting"),
    ]
    n = 4_000_001  # one element over the array limit, really sent (compressed it is small)
    zeros = zlib.compress(b"\0" * (4 * n), 1)
    obj = {**BASES["r0"]["lidar"], "angles": ext("<f4", [n], zeros, True), "ranges": ext("<f4", [n], zeros, True)}
    out.append(Bad("scan", robot_key("r0", "scan"), pack(obj), frozenset({"size"}), "size:array_limit"))
    return out
