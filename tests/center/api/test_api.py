"""The REST API on a real uvicorn server over a running (lockstep-stepped) mission."""

from __future__ import annotations

import socket

import httpx
import pytest

from center.api import ApiServer, create_app
from center.runtime import ServiceBackend

TOKEN = "s3cret-token"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def api(mini_mission):
    mm = mini_mission(robots=2)
    mm.step(60)
    port = _free_port()
    server = ApiServer(create_app(ServiceBackend(mm.service), TOKEN), "127.0.0.1", port)
    server.start()
    with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10.0) as client:
        yield client, mm
    server.stop()


def test_mission_lists_state_time_and_robots(api) -> None:
    client, mm = api
    body = client.get("/mission").raise_for_status().json()
    assert body["mission_id"] == "m" and body["state"] == "running"
    assert body["sim_time_s"] == pytest.approx(mm.t, abs=0.5)
    assert 0.0 < body["explored_fraction"] <= 1.0
    assert sorted(r["id"] for r in body["robots"]) == ["r0", "r1"]
    robot = body["robots"][0]
    assert set(robot) >= {"id", "pose", "mode", "path", "progress"}
    assert robot["path"][0]["kind"] == "turnaround"


def test_robot_endpoints(api) -> None:
    client, _ = api
    assert [r["id"] for r in client.get("/robots").json()] == ["r0", "r1"]
    assert client.get("/robots/r1").json()["id"] == "r1"
    missing = client.get("/robots/nobody")
    assert missing.status_code == 404 and "nobody" in missing.json()["detail"]


def test_map_metrics_objects_docs(api) -> None:
    client, _ = api
    png = client.get("/map.png")
    assert png.headers["content-type"] == "image/png" and png.content[:8] == b"\x89PNG\r\n\x1a\n"
    metrics = client.get("/metrics").json()
    for key in ("terminated", "explored_fraction", "t_c_min", "d_c_m", "d_lb", "t_lb", "o_comp", "o_rms",
                "objects", "robots", "planning", "messages", "method", "seed", "scene", "robots_count"):
        assert key in metrics
    assert metrics["messages"]["received"] > 0
    objects = client.get("/objects").json()
    assert objects and {"instance", "category", "points", "completeness", "tasks", "viewpoint_candidates",
                        "viewpoint_rejections"} <= set(objects[0])
    searched = [o for o in objects if o["viewpoint_candidates"]]
    assert all(sum(o["viewpoint_rejections"].values()) <= o["viewpoint_candidates"] for o in searched)
    assert {o["category"] for o in objects} <= {"table", "chair", "shelf"}
    assert client.get("/docs").status_code == 200
    spec = client.get("/openapi.json").json()
    assert {"/mission", "/robots", "/robots/{robot_id}", "/map.png", "/metrics"} <= set(spec["paths"])


def test_commands_need_the_bearer_token(api) -> None:
    client, mm = api
    assert client.post("/mission/pause").status_code == 401
    assert client.post("/mission/pause", headers={"Authorization": "Bearer wrong"}).status_code == 401
    auth = {"Authorization": f"Bearer {TOKEN}"}
    assert client.post("/mission/pause", headers=auth).json() == {"state": "paused"}
    assert client.post("/mission/resume", headers=auth).json() == {"state": "running"}
    assert client.post("/mission/explode", headers=auth).status_code == 404
    assert client.post("/mission/abort", headers=auth).json() == {"state": "aborted"}
    assert mm.core.done


def test_commands_are_off_without_a_token(mini_mission) -> None:
    mm = mini_mission(robots=1)
    port = _free_port()
    server = ApiServer(create_app(ServiceBackend(mm.service), None), "127.0.0.1", port)
    server.start()
    try:
        r = httpx.post(f"http://127.0.0.1:{port}/mission/abort", headers={"Authorization": "Bearer x"})
        assert r.status_code == 403 and not mm.core.done
    finally:
        server.stop()


def test_map_png_is_drawn_at_most_once_per_interval_and_outside_the_lock(mini_mission, monkeypatch) -> None:
    import threading

    import center.runtime as runtime
    from center.report import draw_map_png, map_drawing

    mm = mini_mission(robots=2)
    mm.step(20)
    backend = ServiceBackend(mm.service)
    first = backend.map_png()
    assert first[:4] == b"\x89PNG" and backend.map_png() is first  # within the interval: no new drawing
    monkeypatch.setattr(runtime, "MAP_PNG_MIN_INTERVAL_S", 0.0)
    mm.step(20)
    assert backend.map_png() != first  # the robots moved: a new picture once the interval is over
    with mm.service.lock:
        drawing = map_drawing(mm.core)
    out: list[bytes] = []
    threads = [threading.Thread(target=lambda: out.append(draw_map_png(drawing))) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(out) == 2 and out[0] == out[1]  # two threads draw at once: no shared pyplot state
