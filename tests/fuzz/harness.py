"""Delivering bad messages to a running ``CenterService`` and checking what it did with each.

``Feeder`` calls the very handlers the service registered on its transport (what ``InMemoryTransport``
and ``ZenohTransport`` call after the wire), then pumps the service, so the decode-validate-apply path
is the production one. Shared by the tests and ``benchmarks/bench_fuzz.py``.
"""

from __future__ import annotations

import json
import socket
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from protocol import keys
from sim_agents.lockstep import LockstepWorld

from .bad_messages import Bad
from .mission_state import MISSION

T = TypeVar("T")
QUIET = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much,
         HealthCheck.function_scoped_fixture]


def fuzz_settings(max_examples: int) -> settings:
    """Deterministic (derandomized, no example database) so CI sees the same inputs every run."""
    return settings(max_examples=max_examples, derandomize=True, database=None, deadline=None,
                    suppress_health_check=QUIET, print_blob=False)


def collect(strategy: st.SearchStrategy[T], n: int) -> list[T]:
    """``n`` deterministic draws of ``strategy`` (generation only), for batch sends and benchmarks."""
    out: list[T] = []

    @settings(fuzz_settings(n), phases=[Phase.generate])
    @given(strategy)
    def draw(value: T) -> None:
        out.append(value)

    draw()
    return out


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _fingerprint(world: LockstepWorld) -> tuple[Any, ...]:
    """A cheap per-message view of the stored state (the full digest is taken before and after)."""
    core = world.core
    c = core.counters
    robots = tuple((r.id, r.last_seq, r.last_seen, r.x, r.y, r.revision, r.task_index, len(r.path), r.lost)
                   for r in core.robots.values())
    return (c.received, c.scans, c.statuses, c.stale, core.map._version, core.objects.frames, robots, core.state)


@dataclass
class Feeder:
    """Feeds bad input to the service's own transport handlers; asserts one clear rejection each."""

    world: LockstepWorld
    sent: Counter[str] = field(default_factory=Counter)
    reasons: Counter[str] = field(default_factory=Counter)
    handlers: dict[str, Callable[[str, bytes], None]] = field(init=False)
    alive: Callable[[str, bool], None] = field(init=False)

    def __post_init__(self) -> None:
        bus = self.world.bus
        wanted = {keys.all_robots(MISSION, leaf): leaf for leaf in ("status", "scan")}
        self.handlers = {wanted[expr]: h for expr, h in bus.subscribers if expr in wanted}
        assert set(self.handlers) == {"status", "scan"}, "the service did not subscribe to status and scan"
        lively = [h for expr, h in bus.liveliness_subs if expr == keys.all_robots(MISSION, "alive")]
        assert len(lively) == 1
        self.alive = lively[0]

    @property
    def total(self) -> int:
        return sum(self.sent.values())

    def _expect_one(self, before: tuple[int, Counter[str]], fp: tuple[Any, ...], allowed: frozenset[str],
                    what: str) -> None:
        c = self.world.core.counters
        assert c.rejected == before[0] + 1, f"{what}: {c.rejected - before[0]} rejections, expected 1"
        (reason,) = (c.rejected_by_reason - before[1]).keys()
        assert reason in allowed, f"{what}: rejected as {reason!r}, expected one of {sorted(allowed)}"
        assert _fingerprint(self.world) == fp, f"{what}: the stored state changed"
        self.reasons[reason] += 1

    def feed(self, bad: Bad) -> None:
        core = self.world.core
        before = (core.counters.rejected, Counter(core.counters.rejected_by_reason))
        fp = _fingerprint(self.world)
        self.handlers[bad.leaf](bad.key, bad.payload)
        self.world.service.pump()
        self.sent[bad.kind] += 1
        self._expect_one(before, fp, bad.reasons, f"{bad.kind} on {bad.key!r}")

    def feed_alive(self, key: str, reason: str) -> None:
        """A liveliness token appearing and vanishing: two rejections, no robot marked lost."""
        core = self.world.core
        for alive in (True, False):
            before = (core.counters.rejected, Counter(core.counters.rejected_by_reason))
            fp = _fingerprint(self.world)
            self.alive(key, alive)
            self.world.service.pump()
            self.sent["alive"] += 1
            self._expect_one(before, fp, frozenset({reason}), f"liveliness {alive} on {key!r}")


def wait_until(condition: Callable[[], bool], timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.01)


@dataclass
class ZenohCenter:
    """A second ``CenterService`` over the same mission core, on a real Zenoh peer on loopback."""

    world: LockstepWorld
    port: int = field(default_factory=free_port)

    def __post_init__(self) -> None:
        from center.service import CenterService
        from protocol.transport import ZenohOptions, ZenohTransport

        self.endpoint = f"tcp/127.0.0.1:{self.port}"
        self.transport = ZenohTransport(ZenohOptions(listen=(self.endpoint,)))
        self.service = CenterService(self.world.core, self.transport, self.world.clock.now)
        self.service.start()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.service.run, args=(self.stop,), kwargs={"period_s": 0.01},
                                       name="fuzz-center", daemon=True)
        self.thread.start()

    def client(self) -> Any:
        """A Zenoh client session of an attacker connected to this center."""
        import zenoh

        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps("client"))
        conf.insert_json5("connect/endpoints", json.dumps([self.endpoint]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        return zenoh.open(conf)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=10)
        self.service.close()
        self.transport.close()


def zenoh_deliveries(key: str) -> int:
    """How many of the center's two subscriptions Zenoh delivers ``key`` to (0 for a refused key)."""
    import zenoh

    try:
        ke = zenoh.KeyExpr(key)
    except zenoh.ZError:
        return 0
    return sum(zenoh.KeyExpr(keys.all_robots(MISSION, leaf)).intersects(ke) for leaf in ("status", "scan"))
