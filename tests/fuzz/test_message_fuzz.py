"""Issue 6.4, the wire side: >= 10 000 bad messages at every key the center listens to.

Malformed msgpack, wrong types, NaN/inf poses, huge and forged arrays, unknown robot ids, wrong
protocol versions and wildcard characters in robot ids, on the status and scan subscriptions, the
liveliness tokens and the state queryable. Each must be refused with a clear reason and counted once
(also in GET /metrics); nothing stored may change; the service keeps running and still accepts a valid
message. The bulk goes through the service's own transport handlers; a few thousand go over a real
Zenoh session on loopback to a running ``CenterService``.
"""

from __future__ import annotations

import zlib
from collections import Counter
from collections.abc import Callable, Iterator

import httpx
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from center.api import ApiServer, create_app
from center.runtime import ServiceBackend
from protocol import MissionSummary, decode, encode, keys
from sim_agents.lockstep import LockstepWorld

from .bad_messages import Bad, bad_liveliness, bad_messages, oversized_payloads, robot_key, valid_status
from .harness import Feeder, ZenohCenter, collect, free_port, fuzz_settings, wait_until, zenoh_deliveries
from .mission_state import MISSION, build_fuzz_mission, rejections, stored_state

DIRECT_EXAMPLES, BATCH = 1_000, 10  # 10 000 messages through the handlers
ZENOH_MESSAGES = 2_500
LIVELINESS_EXAMPLES = 150
batches = st.lists(bad_messages, min_size=BATCH, max_size=BATCH)
"""Drawn ten at a time: hypothesis spends less per message than with one per example."""


@pytest.fixture(scope="module")
def world() -> Iterator[LockstepWorld]:
    """The paused two-robot mission every test here attacks (built once: it takes a few seconds)."""
    w = build_fuzz_mission()
    yield w
    w.close()


def _accepts_a_valid_status(world: LockstepWorld, send: Callable[[str, bytes], None]) -> None:
    """After the flood the center still takes a genuine status (it changes r0's pose, as it should)."""
    r0 = world.core.robots["r0"]
    statuses = world.core.counters.statuses
    status = valid_status("r0", seq=r0.last_seq + 1, sim_time=r0.last_seen + 0.1)
    send(robot_key("r0", "status"), encode(status))
    wait_until(lambda: world.core.counters.statuses == statuses + 1, 20.0, "the valid status")
    assert (world.core.robots["r0"].x, world.core.robots["r0"].y) == (status.pose.x, status.pose.y)


def test_ten_thousand_bad_messages(world: LockstepWorld, record_property: pytest.RecordProperty) -> None:
    before = stored_state(world.core)
    rejected0, _ = rejections(world.core)
    feeder = Feeder(world)

    @fuzz_settings(DIRECT_EXAMPLES)
    @given(batches)
    def attack(batch: list[Bad]) -> None:
        for bad in batch:
            feeder.feed(bad)

    attack()
    for bad in oversized_payloads():
        feeder.feed(bad)
    assert feeder.total >= 10_000, feeder.sent
    assert world.core.counters.rejected == rejected0 + feeder.total
    assert "internal" not in world.core.counters.rejected_by_reason, "a handler raised: a bug, see the log"
    assert stored_state(world.core) == before
    kinds = {k.split(":")[0] for k in feeder.sent}
    assert {"garbage", "version", "field", "id", "key", "array", "size"} <= kinds, kinds
    print(f"\nfuzz: {feeder.total} bad messages through the handlers, rejected by reason {dict(feeder.reasons)}")
    record_property("bad_messages_direct", feeder.total)

    def send(key: str, payload: bytes) -> None:
        feeder.handlers["status"](key, payload)
        world.service.pump()

    _accepts_a_valid_status(world, send)


def test_bad_liveliness_tokens(world: LockstepWorld) -> None:
    """Tokens of robots not on the roster, or with wildcard ids, are counted and mark no one lost."""
    before = stored_state(world.core)
    feeder = Feeder(world)

    @fuzz_settings(LIVELINESS_EXAMPLES)
    @given(bad_liveliness())
    def attack(case: tuple[str, str]) -> None:
        feeder.feed_alive(*case)

    attack()
    assert feeder.total >= 2 * 100
    assert stored_state(world.core) == before


def test_state_queryable_ignores_odd_selectors(world: LockstepWorld) -> None:
    before = stored_state(world.core)
    for selector in (keys.center_state(MISSION), f"asyncscan/{MISSION}/**", "asyncscan/*/center/state", "**"):
        replies = world.bus.endpoint().query(selector)
        assert [decode(r, MissionSummary).mission_id for r in replies] == [MISSION], selector
    assert stored_state(world.core) == before


def test_rejections_show_in_metrics(world: LockstepWorld) -> None:
    """GET /metrics reports the same counters, per reason, as the core keeps."""
    port = free_port()
    server = ApiServer(create_app(ServiceBackend(world.service), "t0ken"), "127.0.0.1", port)
    server.start()
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10) as client:
            m0 = client.get("/metrics").raise_for_status().json()["messages"]
            feeder = Feeder(world)
            for bad in [bad for batch in collect(batches, 20) for bad in batch]:
                feeder.feed(bad)
            m1 = client.get("/metrics").raise_for_status().json()["messages"]
    finally:
        server.stop()
    assert m1["rejected"] - m0["rejected"] == feeder.total
    delta = Counter(m1["rejected_by_reason"]) - Counter(m0["rejected_by_reason"])
    assert delta == feeder.reasons
    assert m1["received"] == m0["received"] and m1["bytes"] == m0["bytes"]
    assert m1["rejected_by_reason"] == dict(world.core.counters.rejected_by_reason)


def test_bad_messages_over_real_zenoh(world: LockstepWorld, record_property: pytest.RecordProperty) -> None:
    import zenoh

    bads = [bad for batch in collect(batches, ZENOH_MESSAGES // BATCH) for bad in batch]
    ghosts = [robot_key(f"ghost{i}", "alive") for i in range(20)]
    center = ZenohCenter(world)
    attacker = center.client()
    try:
        for leaf in ("status", "scan"):  # wait until the center's subscriptions reached the attacker
            pub = attacker.declare_publisher(robot_key("r0", leaf))
            wait_until(lambda p=pub: p.matching_status.matching, 20.0, f"a route to the {leaf} subscriber")
            pub.undeclare()
        before = stored_state(world.core)
        rejected0, reasons0 = rejections(world.core)
        expected, refused = 0, 0
        for bad in bads:
            try:
                attacker.put(bad.key, bad.payload, congestion_control=zenoh.CongestionControl.BLOCK)
            except zenoh.ZError:
                refused += 1  # Zenoh itself refuses the key expression (e.g. "r?0", "a//b", "")
                continue
            expected += zenoh_deliveries(bad.key)
        tokens = [attacker.liveliness().declare_token(k) for k in ghosts]
        expected += len(ghosts)
        wait_until(lambda: world.core.counters.rejected >= rejected0 + expected, 60.0,
                   f"{expected} rejections (have {world.core.counters.rejected - rejected0})")
        for token in tokens:
            token.undeclare()
        expected += len(ghosts)
        wait_until(lambda: world.core.counters.rejected >= rejected0 + expected, 30.0, "token drops")
        for selector in (keys.center_state(MISSION), f"asyncscan/{MISSION}/**"):
            replies = [r.ok.payload.to_bytes() for r in attacker.get(selector, timeout=5.0) if r.ok is not None]
            assert [decode(r, MissionSummary).state for r in replies] == ["paused"], selector
        assert stored_state(world.core) == before

        def send(key: str, payload: bytes) -> None:
            attacker.put(key, payload, congestion_control=zenoh.CongestionControl.BLOCK)

        _accepts_a_valid_status(world, send)  # sent last: every bad one before it has arrived
        rejected, reasons = rejections(world.core)
        assert rejected == rejected0 + expected, "a bad message was counted twice or not at all"
        assert "internal" not in reasons
        assert center.thread.is_alive()
    finally:
        attacker.close()
        center.close()
    delta = Counter(reasons) - Counter(reasons0)
    print(f"\nfuzz: {len(bads) - refused} bad messages over Zenoh ({refused} keys refused by Zenoh itself), "
          f"{expected} deliveries, rejected by reason {dict(delta)}")
    record_property("bad_messages_zenoh", len(bads) - refused + 2 * len(ghosts))



def _found_by_fuzzing() -> list[tuple[str, Bad]]:
    """Inputs the fuzzing found, now refused by the protocol with a clear reason. The first three passed
    validation and raised inside the center's mapping code (counted as "internal" after the scan had
    been counted as received); an instance id below -1 was taken silently; the wrapped shape was
    refused only by accident, as "msgpack" (a failed reshape) instead of "size"."""
    from .bad_messages import BASES, ext, ext_of, pack

    lidar, depth = BASES["r0"]["lidar"], BASES["r0"]["depth"]
    inf_angles = ext_of(np.full(16, np.inf, np.float32))
    n = 3_000_000
    beams = ext("<f4", [n], zlib.compress(np.ones(n, np.float32).tobytes()), compressed=True)
    long_scan = {**lidar, "angles": beams, "ranges": beams}
    wrapped = ext("<f4", [2**32, 2**32], b"")  # np.prod wrapped this to 0 elements
    key = robot_key("r0", "scan")
    return [
        ("inf beam angle (NaN ray end points)", Bad("scan", key, pack({**lidar, "angles": inf_angles}), SCHEMA_ONLY, "")),
        ("3 M beams (ray sampling over its cap)", Bad("scan", key, pack(long_scan), SCHEMA_ONLY, "")),
        ("instance id 40 000 (TSDF labels are 15 bits)",
         Bad("scan", key, pack({**depth, "instance": ext_of(np.full((6, 8), 40_000, np.int32))}), SCHEMA_ONLY, "")),
        ("instance id -5", Bad("scan", key, pack({**depth, "instance": ext_of(np.full((6, 8), -5, np.int32))}),
                                SCHEMA_ONLY, "")),
        ("array shape whose product wraps in int64", Bad("scan", key, pack({**lidar, "angles": wrapped}),
                                                         frozenset({"size"}), "")),
    ]


SCHEMA_ONLY = frozenset({"schema"})


@pytest.mark.parametrize("what, bad", _found_by_fuzzing(), ids=lambda v: v if isinstance(v, str) else "")
def test_found_by_fuzzing(world: LockstepWorld, what: str, bad: Bad) -> None:
    feeder = Feeder(world)
    feeder.feed(bad)
    assert "internal" not in world.core.counters.rejected_by_reason, what
