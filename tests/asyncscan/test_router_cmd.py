"""``asyncscan router`` and the deployment-facing flags of ``asyncscan agent``: one-line errors, clean stop."""

from __future__ import annotations

import importlib.util
import signal
import socket
import subprocess
import sys
import time

import pytest

from protocol.transport import ZenohOptions, ZenohTransport

PY = [sys.executable, "-m", "asyncscan"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _one_line_error(result: subprocess.CompletedProcess[str]) -> str:
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2 and len(lines) == 1 and "error" in lines[0], (result.returncode, result.stderr)
    return lines[0]


@pytest.mark.parametrize("argv", [
    ["router", "--listen", "carrier-pigeon"],
    ["router", "--zenoh-config", "/nonexistent.json5"],
    ["agent", "--robot-id", "r0", "--driver", "teleport"],
])
def test_bad_arguments_exit_2(argv: list[str]) -> None:
    _one_line_error(subprocess.run([*PY, *argv], capture_output=True, text=True, timeout=60))


@pytest.mark.skipif(importlib.util.find_spec("rclpy") is not None, reason="ROS 2 is sourced here")
def test_ros2_driver_without_ros_says_to_source_it() -> None:
    result = subprocess.run([*PY, "agent", "--robot-id", "tb3_1", "--driver", "ros2"], capture_output=True,
                            text=True, timeout=60)
    assert "source ROS 2" in _one_line_error(result)


def test_router_prints_where_it_listens_relays_and_stops_on_sigint() -> None:
    port = _free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    proc = subprocess.Popen([*PY, "router", "--listen", endpoint], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert "listening on" in line and endpoint in line, line
        a = ZenohTransport(ZenohOptions(mode="client", connect=(endpoint,)))
        b = ZenohTransport(ZenohOptions(mode="client", connect=(endpoint,)))
        got: list[bytes] = []
        sub = b.subscribe("asyncscan/t/**", lambda _k, p: got.append(p))
        deadline = time.monotonic() + 10
        while not got and time.monotonic() < deadline:
            a.publish("asyncscan/t/x", b"hello")
            time.sleep(0.1)
        sub.close()
        a.close()
        b.close()
        assert got and got[0] == b"hello"  # two clients reach each other only through the router
        busy = subprocess.run([*PY, "router", "--listen", endpoint], capture_output=True, text=True, timeout=60)
        assert "cannot start the router" in _one_line_error(busy)
    finally:
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=15)
    assert rc == 0
