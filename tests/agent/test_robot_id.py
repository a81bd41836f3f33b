"""``--robot-id auto``: agents claim distinct ids r0, r1, ... over liveliness tokens (in-memory transport)."""

from __future__ import annotations

import threading

import pytest

from agent.robot_id import Claim, ClaimError, claim_robot_id
from protocol import keys
from protocol.transport import InMemoryBus


def test_sequential_claims_count_up_and_released_ids_come_back() -> None:
    bus = InMemoryBus()
    a = claim_robot_id(bus.endpoint(), "m", settle_s=0)
    b = claim_robot_id(bus.endpoint(), "m", settle_s=0)
    assert (a.robot_id, a.index, b.robot_id, b.index) == ("r0", 0, "r1", 1)
    a.close()  # the agent stopped (or its session died): its token is gone
    assert claim_robot_id(bus.endpoint(), "m", settle_s=0).robot_id == "r0"
    assert claim_robot_id(bus.endpoint(), "other-mission", settle_s=0).robot_id == "r0"


def test_a_robot_started_with_an_explicit_id_is_skipped() -> None:
    bus = InMemoryBus()
    bus.endpoint().declare_liveliness(keys.robot_alive("m", "r0"))
    assert claim_robot_id(bus.endpoint(), "m", settle_s=0).robot_id == "r1"


def test_simultaneous_claims_end_distinct() -> None:
    bus = InMemoryBus()
    barrier = threading.Barrier(3)
    got: dict[str, Claim] = {}

    def claim(nonce: str) -> None:
        barrier.wait()
        got[nonce] = claim_robot_id(bus.endpoint(), "m", settle_s=0.2, nonce=nonce)

    threads = [threading.Thread(target=claim, args=(n,)) for n in ("aaa", "bbb", "ccc")]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=20)
    assert sorted(c.robot_id for c in got.values()) == ["r0", "r1", "r2"]


def test_no_free_id_or_interrupted_is_an_error() -> None:
    bus = InMemoryBus()
    claim_robot_id(bus.endpoint(), "m", settle_s=0, max_robots=1)
    with pytest.raises(ClaimError, match="taken"):
        claim_robot_id(bus.endpoint(), "m", settle_s=0, max_robots=1)
    stop = threading.Event()
    stop.set()
    with pytest.raises(ClaimError, match="interrupted"):
        claim_robot_id(bus.endpoint(), "m", settle_s=1.0, stop=stop)
    with pytest.raises(ValueError):
        claim_robot_id(bus.endpoint(), "m", prefix="r/*")
