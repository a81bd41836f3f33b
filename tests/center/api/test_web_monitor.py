"""The web monitor's routes (``/``, its static files, ``/map/grid``, ``/events``) on a real uvicorn server."""

from __future__ import annotations

import base64
import json
import re
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import httpx
import numpy as np
import pytest

from center.api import ApiServer, create_app
from center.runtime import ServiceBackend


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class CountingBackend(ServiceBackend):
    """The real backend, counting live frames: shows when a stream stops asking for them."""

    frames = 0

    def monitor_snapshot(self, events_after: int = 0, trail_from: dict[str, int] | None = None) -> dict[str, Any]:
        self.frames += 1
        return super().monitor_snapshot(events_after, trail_from)


@pytest.fixture
def monitor(mini_mission):
    """Two robots in the two-room scene, 12 simulated seconds in; the backend listened from the start."""
    mm = mini_mission(robots=2)
    backend = CountingBackend(mm.service)
    mm.step(60)
    port = _free_port()
    server = ApiServer(create_app(backend), "127.0.0.1", port)
    server.start()
    with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10.0) as client:
        yield client, mm, backend, server
    server.stop()


def _snapshots(response: httpx.Response) -> Iterator[tuple[int, dict[str, Any]]]:
    """(SSE id, data) of each ``snapshot`` event of an open stream."""
    event_id, kind = None, None
    for line in response.iter_lines():
        if line.startswith("id: "):
            event_id = int(line[4:])
        elif line.startswith("event: "):
            kind = line[7:]
        elif line.startswith("data: ") and kind == "snapshot":
            assert event_id is not None
            yield event_id, json.loads(line[6:])


def test_the_page_and_its_files_come_from_the_center(monitor) -> None:
    client, *_ = monitor
    page = client.get("/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    html = page.text
    assert "<canvas" in html and 'id="explored-m2"' in html and 'id="robot-layer"' in html
    links = re.findall(r'(?:src|href)="([^"]+)"', html)
    assert "static/monitor.js" in links and "static/monitor.css" in links
    for link in links:
        assert "//" not in link, f"external file {link}"  # no CDN, no absolute URL
        if not link.startswith("data:"):
            assert client.get("/" + link).status_code == 200, link
    js = client.get("/static/monitor.js").text
    assert 'new EventSource("events")' in js and "http" not in js.replace("http://www.w3.org/2000/svg", "")
    assert "/" in client.get("/openapi.json").json()["paths"]


def test_map_grid_is_the_known_occupancy_window(monitor) -> None:
    client, mm, *_ = monitor
    grid = client.get("/map/grid").raise_for_status().json()
    cells = np.frombuffer(base64.b64decode(grid["cells"]), dtype=np.uint8)
    assert cells.size == grid["width"] * grid["height"] > 0
    assert set(np.unique(cells)) <= {0, 1, 2} and (cells == 1).any() and (cells == 2).any()
    cells = cells.reshape(grid["height"], grid["width"])
    res = grid["resolution"]
    assert (cells == 1).sum() * res**2 == pytest.approx(mm.core.map.known_free_area_m2())
    for robot in mm.core.robots.values():  # every robot stands on the map, on a free cell
        ix = int((robot.x - grid["origin_x"]) / res)
        iy = int((robot.y - grid["origin_y"]) / res)
        assert cells[iy, ix] == 1
    assert grid["version"] == mm.core.counters.scans


def test_events_stream_snapshots_then_only_what_changed(monitor) -> None:
    client, mm, *_ = monitor
    with client.stream("GET", "/events", params={"period_s": 0.1}) as response:
        assert response.headers["content-type"].startswith("text/event-stream")
        frames = _snapshots(response)
        seq, first = next(frames)
        assert first["state"] == "running" and first["seq"] == seq > 0
        assert [r["id"] for r in first["robots"]] == ["r0", "r1"]
        types = {e["type"] for e in first["events"]}
        assert {"mission_started", "robot_joined", "planning_round"} <= types
        assert [e["seq"] for e in first["events"]] == sorted(e["seq"] for e in first["events"])
        for robot in first["robots"]:
            assert robot["mode"] in ("explorer", "reconstructor")
            assert robot["trail_from"] == 0 and len(robot["trail"]) == robot["trail_len"] > 0
            assert robot["done"], "a new client gets the finished tasks"
            assert all({"x", "y", "kind", "route"} <= set(t) for t in robot["queued"])
            assert first["modes"][robot["id"]][0][1] == "explorer"
        assert first["explored_m2"] > 0 and 0 < first["explored_fraction"] <= 1

        mm.step(25)  # the mission goes on while the stream is open
        later = next(frame for _, frame in frames if frame["sim_time_s"] > first["sim_time_s"])
        assert later["seq"] >= seq and all(e["seq"] > seq for e in later["events"])
        for robot, before in zip(later["robots"], first["robots"], strict=True):
            assert robot["trail_from"] >= before["trail_len"] and robot["done"] == []


def test_a_reconnecting_client_resumes_after_its_last_event(monitor) -> None:
    client, mm, *_ = monitor
    last = mm.core.events.count // 2
    with client.stream("GET", "/events", headers={"Last-Event-ID": str(last)}) as response:
        _, frame = next(_snapshots(response))
    assert frame["events"] and all(e["seq"] > last for e in frame["events"])
    with client.stream("GET", "/events", headers={"Last-Event-ID": "999999"}) as response:
        _, frame = next(_snapshots(response))  # an id from another center process: start afresh
    assert frame["events"][0]["seq"] == 1


def test_the_stream_stops_when_the_client_leaves(monitor) -> None:
    client, _, backend, _ = monitor
    with client.stream("GET", "/events", params={"period_s": 0.1}) as response:
        frames = _snapshots(response)
        next(frames)
        next(frames)
    time.sleep(0.5)
    settled = backend.frames
    time.sleep(1.0)
    assert backend.frames <= settled + 1


def test_the_server_stops_with_a_stream_open(monitor) -> None:
    client, _, _, server = monitor
    ended = threading.Event()

    def follow() -> None:
        try:
            with client.stream("GET", "/events", params={"period_s": 0.1}) as response:
                for _ in _snapshots(response):
                    pass
        except httpx.HTTPError:
            pass
        ended.set()

    reader = threading.Thread(target=follow, daemon=True)
    reader.start()
    time.sleep(0.5)
    t0 = time.monotonic()
    server.stop()
    assert not server.thread.is_alive() and time.monotonic() - t0 < 3.0
    assert ended.wait(3.0)
