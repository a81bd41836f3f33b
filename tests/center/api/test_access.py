"""Access control of the REST API: reads are open (on loopback), anything that changes the mission
needs the bearer token from the settings. Checked on every route the app has, so a new route that
changes the mission without ``AuthDep`` fails here."""

from __future__ import annotations

import socket

import httpx
import pytest
from fastapi.routing import APIRoute

from center.api import ApiServer, create_app
from center.api.deps import require_token
from center.runtime import ServiceBackend

TOKEN = "access-test-token"
READ_METHODS = {"GET", "HEAD"}
STREAMS = {"/events"}  # endless server-sent events: only the status line is read


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _dependencies(route: APIRoute) -> set[object]:
    stack, calls = list(route.dependant.dependencies), set()
    while stack:
        dep = stack.pop()
        calls.add(dep.call)
        stack.extend(dep.dependencies)
    return calls


@pytest.fixture
def served(mini_mission):
    """The API over a running two-robot mission, on a free loopback port, with ``TOKEN``."""
    mm = mini_mission(robots=2)
    mm.step(20)
    app = create_app(ServiceBackend(mm.service), TOKEN)
    server = ApiServer(app, "127.0.0.1", _free_port())
    server.start()
    with httpx.Client(base_url=f"http://127.0.0.1:{server.port}", timeout=10.0) as client:
        yield app, client, mm
    server.stop()


def _routes(routes: list[object]) -> list[APIRoute]:
    """Every ``APIRoute``, also inside included routers (newer FastAPI keeps those as wrappers)."""
    out: list[APIRoute] = []
    for route in routes:
        if isinstance(route, APIRoute):
            out.append(route)
        sub = getattr(route, "original_router", None)
        if sub is not None:
            out += _routes(sub.routes)
    return out


def _operations(client: httpx.Client) -> list[tuple[str, str]]:
    """(METHOD, path) of every operation the published OpenAPI spec lists."""
    spec = client.get("/openapi.json").raise_for_status().json()
    return [(m.upper(), p) for p, ops in spec["paths"].items() for m in ops]


def _concrete(path: str) -> str:
    return path.replace("{robot_id}", "r0").replace("{action}", "pause")


def test_every_route_that_changes_something_requires_the_token(served) -> None:
    app, client, _ = served
    routes = _routes(app.routes)
    assert {r.path for r in routes} >= {p for _, p in _operations(client)}, "a route was missed"
    writes = [r for r in routes if r.methods - READ_METHODS]
    assert writes, "no mission control routes found"
    for route in writes:
        assert require_token in _dependencies(route), f"{sorted(route.methods)} {route.path} has no AuthDep"


def test_reads_need_no_token(served) -> None:
    _, client, _ = served
    reads = [p for m, p in _operations(client) if m == "GET"]
    assert {"/mission", "/robots", "/robots/{robot_id}", "/metrics", "/map.png", "/objects"} <= set(reads)
    for path in reads:
        url = _concrete(path)
        if path in STREAMS:
            with client.stream("GET", url) as response:
                assert response.status_code == 200, url
            continue
        assert client.get(url).status_code == 200, url


def test_writes_refuse_missing_and_wrong_tokens(served) -> None:
    _, client, mm = served
    state = mm.core.state
    writes = [(m, p) for m, p in _operations(client) if m not in READ_METHODS]
    assert writes
    for method, template in writes:
        for path in {_concrete(template), template.replace("{action}", "abort")}:
            for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": f"Basic {TOKEN}"},
                            {"Authorization": TOKEN}, {"X-Api-Token": TOKEN}):
                response = client.request(method, path, headers=headers)
                assert response.status_code == 401, (method, path, headers, response.status_code)
                assert response.headers["www-authenticate"] == "Bearer"
            assert client.request(method, path, params={"token": TOKEN}).status_code == 401
    assert mm.core.state is state
    auth = {"Authorization": f"bearer {TOKEN}"}  # the scheme is case-insensitive (RFC 7235)
    assert client.post("/mission/pause", headers=auth).json() == {"state": "paused"}
