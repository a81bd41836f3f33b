"""The compose router's access control lets the replicated agents (user ``fleet``) claim ids and work.

``deploy/zenoh/router.json5`` is run by ``asyncscan router`` (Zenoh's own ACL code, in router mode) on
a free loopback port, with its users file; clients log in with the compose client files. Two fleet
members claim ids at the same time and get different ones, a third gets the next, and what a claimed
robot publishes reaches the center while the center's path reaches the robot.
"""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import json5
import pytest

from agent.robot_id import Claim, claim_robot_id
from protocol import keys
from protocol.transport import ZenohOptions, ZenohTransport

ZENOH = Path(__file__).resolve().parents[2] / "deploy" / "zenoh"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def router(tmp_path: Path) -> Iterator[tuple[str, Path]]:
    """router.json5 on a loopback port, its users file where the config says /etc/zenoh/users.txt is."""
    cfg = json5.loads((ZENOH / "router.json5").read_text())
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    cfg["listen"]["endpoints"] = [endpoint]
    users = tmp_path / "users.txt"
    users.write_text((ZENOH / "users.txt").read_text())
    cfg["transport"]["auth"]["usrpwd"]["dictionary_file"] = str(users)
    path = tmp_path / "router.json5"
    path.write_text(json.dumps(cfg))
    proc = subprocess.Popen([sys.executable, "-m", "asyncscan", "router", "--zenoh-config", str(path)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    assert endpoint in line, line
    yield endpoint, tmp_path
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=15) == 0


def _client(endpoint: str, user: str) -> ZenohTransport:
    return ZenohTransport(ZenohOptions(mode="client", connect=(endpoint,),
                                       config_file=str(ZENOH / "compose" / f"{user}.json5")))


def _wait(cond, timeout_s: float = 15.0) -> bool:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while not cond() and time.monotonic() < deadline:
        time.sleep(0.05)
    return bool(cond())


def test_fleet_members_claim_distinct_ids_and_reach_the_center(router: tuple[str, Path]) -> None:
    endpoint, _ = router
    center = _client(endpoint, "center")
    members = [_client(endpoint, "fleet") for _ in range(3)]
    try:
        alive: list[str] = []
        statuses: list[str] = []
        center.subscribe_liveliness(keys.all_robots("m", "alive"), lambda k, a: alive.append(k) if a else None)
        center.subscribe(keys.all_robots("m", "status"), lambda k, _p: statuses.append(k))
        claims: dict[int, Claim] = {}

        def claim(i: int) -> None:
            claims[i] = claim_robot_id(members[i], "m", settle_s=1.0)

        threads = [threading.Thread(target=claim, args=(i,)) for i in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=30)
        claim(2)
        assert sorted(c.robot_id for c in claims.values()) == ["r0", "r1", "r2"]
        robot = claims[2].robot_id
        members[2].declare_liveliness(keys.robot_alive("m", robot))
        paths: list[str] = []
        members[2].subscribe(keys.robot_path("m", robot), lambda k, _p: paths.append(k))
        assert _wait(lambda: keys.robot_alive("m", robot) in alive)
        assert _wait(lambda: (members[2].publish(keys.robot_status("m", robot), b"s"), bool(statuses))[1])
        # every later status arrives too: the client must know of the center's subscriber, or it filters
        # its own publications out after the first (the router has to pass the declaration on)
        before = len(statuses)
        for _ in range(20):
            members[2].publish(keys.robot_status("m", robot), b"s")
        assert _wait(lambda: len(statuses) >= before + 20), len(statuses) - before
        assert _wait(lambda: (center.publish(keys.robot_path("m", robot), b"p"), bool(paths))[1])
    finally:
        for t in (*members, center):
            t.close()
