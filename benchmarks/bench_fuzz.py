"""Fuzz throughput: bad messages/s into the center and bad HTTP requests/s into its API, zero crashes.

Run: ``python benchmarks/bench_fuzz.py [--messages 50000] [--zenoh 10000] [--requests 5000]``.
Uses the strategies and harness of ``tests/fuzz`` on the same paused two-robot mission: bad messages
through the service's own transport handlers and over a real Zenoh session on loopback, hostile HTTP
requests (path parameters, tokens, query junk) against a real uvicorn server. Prints one JSON object:
counts, rates, rejections by reason, 5xx count, and whether the stored state stayed unchanged.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import Any
from urllib.parse import quote

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/fuzz is not an installed package

from hypothesis import strategies as st  # noqa: E402

from tests.fuzz.bad_messages import bad_messages, robot_key  # noqa: E402
from tests.fuzz.harness import Feeder, ZenohCenter, collect, wait_until, zenoh_deliveries  # noqa: E402
from tests.fuzz.mission_state import build_fuzz_mission, rejections, stored_state  # noqa: E402
from tests.fuzz.rest import FuzzApi, bad_path_ids, bad_tokens  # noqa: E402

BATCH = 10


def draw_messages(n: int) -> list[Any]:
    return [b for batch in collect(st.lists(bad_messages, min_size=BATCH, max_size=BATCH), max(1, n // BATCH))
            for b in batch]


def bench_direct(n: int) -> dict[str, Any]:
    world = build_fuzz_mission()
    try:
        t0 = time.perf_counter()
        bads = draw_messages(n)
        gen_s = time.perf_counter() - t0
        before = stored_state(world.core)
        feeder = Feeder(world)
        t0 = time.perf_counter()
        for bad in bads:
            feeder.feed(bad)
        wall = time.perf_counter() - t0
        return {"messages": feeder.total, "generate_s": round(gen_s, 2), "handle_s": round(wall, 3),
                "messages_per_s": round(feeder.total / wall), "rejected_by_reason": dict(feeder.reasons),
                "internal_errors": world.core.counters.rejected_by_reason.get("internal", 0),
                "state_unchanged": stored_state(world.core) == before}
    finally:
        world.close()


def bench_zenoh(n: int) -> dict[str, Any]:
    import zenoh

    world = build_fuzz_mission()
    bads = draw_messages(n)
    center = ZenohCenter(world)
    attacker = center.client()
    try:
        for leaf in ("status", "scan"):
            pub = attacker.declare_publisher(robot_key("r0", leaf))
            wait_until(lambda p=pub: p.matching_status.matching, 20.0, "routes")
            pub.undeclare()
        before = stored_state(world.core)
        rejected0, _ = rejections(world.core)
        expected, sent = 0, 0
        t0 = time.perf_counter()
        for bad in bads:
            try:
                attacker.put(bad.key, bad.payload, congestion_control=zenoh.CongestionControl.BLOCK)
            except zenoh.ZError:
                continue
            sent += 1
            expected += zenoh_deliveries(bad.key)
        wait_until(lambda: world.core.counters.rejected >= rejected0 + expected, 120.0, "deliveries")
        wall = time.perf_counter() - t0
        rejected, reasons = rejections(world.core)
        return {"messages": sent, "deliveries": expected, "wall_s": round(wall, 3),
                "messages_per_s": round(sent / wall), "counted_exactly": rejected == rejected0 + expected,
                "internal_errors": reasons.get("internal", 0), "thread_alive": center.thread.is_alive(),
                "state_unchanged": stored_state(world.core) == before}
    finally:
        attacker.close()
        center.close()
        world.close()


def bench_rest(n: int) -> dict[str, Any]:
    import requests  # what schemathesis sends with (httpx refuses some of these header values itself)

    world = build_fuzz_mission()
    api = FuzzApi(world)
    try:
        cases = collect(st.tuples(st.sampled_from(["robot", "command"]), bad_path_ids, bad_tokens), n)
        before = stored_state(world.core)
        t0 = time.perf_counter()
        with requests.Session() as session:
            for kind, ident, token in cases:
                method, prefix = ("GET", "/robots/") if kind == "robot" else ("POST", "/mission/")
                session.request(method, api.base + prefix + quote(ident, safe=""), headers={"Authorization": token},
                                timeout=30)
        wall = time.perf_counter() - t0
        return {"requests": api.requests, "wall_s": round(wall, 3), "requests_per_s": round(api.requests / wall),
                "statuses": {str(k): v for k, v in sorted(api.tally.items())}, "server_errors": api.server_errors,
                "server_alive": api.server.thread.is_alive(), "state_unchanged": stored_state(world.core) == before}
    finally:
        api.close()
        world.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=50_000, help="bad messages through the handlers")
    parser.add_argument("--zenoh", type=int, default=10_000, help="bad messages over real Zenoh")
    parser.add_argument("--requests", type=int, default=5_000, help="hostile HTTP requests")
    args = parser.parse_args()
    logging.disable(logging.WARNING)  # every rejection is logged; the figures are the point here
    out = {"direct": bench_direct(args.messages), "zenoh": bench_zenoh(args.zenoh), "rest": bench_rest(args.requests)}
    out["zero_crashes"] = (out["direct"]["internal_errors"] == 0 and out["zenoh"]["internal_errors"] == 0
                           and out["zenoh"]["thread_alive"] and out["rest"]["server_errors"] == 0
                           and out["rest"]["server_alive"])
    out["zero_state_changes"] = all(out[k]["state_unchanged"] for k in ("direct", "zenoh", "rest"))
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
