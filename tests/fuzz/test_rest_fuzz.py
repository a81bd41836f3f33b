"""Issue 6.4, the REST side: >= 1 000 bad HTTP requests at every endpoint of the OpenAPI spec.

Schemathesis reads the spec the real server publishes (``/openapi.json`` over HTTP) and generates
cases for every operation; hypothesis adds hostile parts to them (wildcard and huge path parameters,
near-miss bearer tokens, junk query parameters), and a fixed list covers what a spec cannot express
(wrong methods, unknown paths, path traversal, huge bodies, headers and URLs). Every response is
checked by schemathesis (status code, content type and body against the spec) or, for requests outside
the spec, for a clear 4xx; the server must answer no 5xx, stay up, and change nothing it stored.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any
from urllib.parse import quote

import httpx
import pytest
import requests
from hypothesis import given
from hypothesis import strategies as st

from .harness import fuzz_settings
from .mission_state import build_fuzz_mission, stored_state
from .rest import STREAMS, TOKEN, FuzzApi, bad_path_ids, bad_tokens, junk_query

schemathesis = pytest.importorskip("schemathesis")

GENERATED = {"/robots/{robot_id}": 150, "/mission/{action}": 150}
"""Schemathesis' own cases per parameterised operation (the others have one possible request)."""
HOSTILE = {"/robots/{robot_id}": 300, "/mission/{action}": 300, "/map.png": 5}
HOSTILE_DEFAULT = 25
"""Hostile cases per operation (``/map.png`` renders a figure: a quarter of a second each)."""


@pytest.fixture(scope="module")
def api() -> Iterator[FuzzApi]:
    server = FuzzApi(build_fuzz_mission())
    yield server
    server.close()
    server.world.close()


def _operations(api: FuzzApi) -> list[Any]:
    schema = schemathesis.openapi.from_url(f"{api.base}/openapi.json")
    ops = [result.ok() for result in schema.get_all_operations()]
    assert {"/mission", "/robots", "/robots/{robot_id}", "/metrics", "/map.png", "/mission/{action}"} <= {
        op.path for op in ops}
    return [op for op in ops if op.path not in STREAMS]


def _generated_cases(api: FuzzApi, op: Any, session: requests.Session) -> int:
    """Schemathesis' own cases for one operation, each response validated against the spec."""
    sent = 0

    @fuzz_settings(GENERATED.get(op.path, 5))
    @given(op.as_strategy())
    def case_ok(case: Any) -> None:
        nonlocal sent
        response = case.call(base_url=api.base, session=session, timeout=30)
        sent += 1
        case.validate_response(response)

    case_ok()
    return sent


def _hostile_cases(api: FuzzApi, op: Any, session: requests.Session) -> int:
    """Cases of one operation with hostile path parameters, tokens and query parameters."""
    sent = 0
    actions = st.one_of(st.sampled_from(["pause", "resume", "abort"]), bad_path_ids)
    path_params = st.fixed_dictionaries({p.name: actions if p.name == "action" else bad_path_ids
                                         for p in op.path_parameters})
    command = op.method.upper() == "POST"

    @fuzz_settings(HOSTILE.get(op.path, HOSTILE_DEFAULT))
    @given(path=path_params, auth=bad_tokens, query=junk_query)
    def case_ok(path: dict[str, str], auth: str, query: dict[str, str]) -> None:
        nonlocal sent
        encoded = {k: quote(v, safe="") for k, v in path.items()}  # schemathesis leaves "%", "?", "#" as is
        case = op.Case(path_parameters=encoded, headers={"Authorization": auth}, query=query)
        response = case.call(base_url=api.base, session=session, timeout=30)
        sent += 1
        assert response.status_code < 500, (op.path, path, auth, response.status_code)
        if command:  # never the right token: the mission is not touched
            assert response.status_code in (401, 404, 422), (path, auth, response.status_code)
        case.validate_response(response)

    case_ok()
    return sent


def _raw_attacks(api: FuzzApi) -> int:
    """Requests no spec describes: wrong methods, unknown paths, traversal, huge parts.

    Each is (method, path, httpx arguments, must_refuse): a request that would change or reach
    something it should not must get a 4xx; a junk-laden read of a real endpoint may succeed.
    """
    big = b"\0" * (8 * 1024 * 1024)
    cases: list[tuple[str, str, dict[str, Any], bool]] = []
    for path in ("/mission", "/robots", "/robots/r0", "/objects", "/metrics", "/map/grid", "/", "/mission/pause",
                 "/mission/abort", "/events"):
        for method in ("PUT", "DELETE", "PATCH"):
            cases.append((method, path, {}, True))
    for path in ("/admin", "/robots/r0/extra", "/mission/pause/now", "/../etc/passwd", "/static/../../etc/passwd",
                 "/static/%2e%2e/%2e%2e/etc/passwd", "/static/..%2f..%2fpyproject.toml", "/%00", "/robots/%00",
                 "/robots/" + "r" * 8000, "/mission/" + "%2F" * 500, "/docs/../mission/abort", "//mission/abort"):
        cases += [("GET", path, {}, True), ("POST", path, {}, True)]
    for action in ("pause", "resume", "abort"):
        for kwargs in (
            {"content": big},
            {"json": {"token": TOKEN, "authorization": f"Bearer {TOKEN}"}},
            {"params": {"token": TOKEN, "access_token": TOKEN}},
            {"headers": {"Cookie": f'token={TOKEN}; authorization="Bearer {TOKEN}"'}},
            {"headers": {"X-Api-Token": TOKEN, "X-Authorization": f"Bearer {TOKEN}"}},
            {"headers": {"Authorization": "Bearer " + "x" * 12_000}},
            {"headers": {"Authorization": b"Bearer \xe9\xff"}},
            {"headers": {"Content-Type": "application/json"}, "content": b"{" * 10_000},
        ):
            cases.append(("POST", f"/mission/{action}", kwargs, True))
    cases += [
        ("GET", "/mission", {"content": big}, False),
        ("GET", "/robots/r0", {"headers": {f"X-Junk-{i}": "y" * 100 for i in range(90)}}, False),
        ("GET", "/robots", {"params": {"x": ["1"] * 500}}, False),
    ]
    for value in ("nan", "inf", "-1", "0", "1e309", "abc", "", "0.01", "11"):  # refused before any streaming
        cases.append(("GET", "/events", {"params": {"period_s": value}}, True))
    dropped = 0
    with httpx.Client(base_url=api.base, timeout=30) as client:
        for method, path, kwargs, must_refuse in cases:
            try:
                response = client.request(method, path, **kwargs)
            except (httpx.RemoteProtocolError, httpx.WriteError):  # closed on a request over the server's limits
                dropped += 1
                continue
            assert response.status_code < 500, (method, path, response.status_code, response.text[:200])
            if must_refuse:  # refused, or redirected (``/robots//`` -> ``/robots/``): never served
                assert response.status_code >= 300, (method, path[:80], response.status_code)
            if response.headers.get("content-type", "").startswith("application/json") and response.is_error:
                assert "detail" in response.json(), (method, path[:80], response.text[:200])
    assert dropped <= 6, f"{dropped} connections dropped"  # only the oversized ones may be
    return len(cases)


def test_a_thousand_bad_requests(api: FuzzApi, record_property: pytest.RecordProperty) -> None:
    before = stored_state(api.world.core)
    ops = _operations(api)
    with requests.Session() as session:
        generated = sum(_generated_cases(api, op, session) for op in ops)
        hostile = sum(_hostile_cases(api, op, session) for op in ops)
    raw = _raw_attacks(api)
    assert api.server_errors == 0, api.tally
    assert api.requests >= 1_000, api.tally
    assert api.server.thread.is_alive()
    assert stored_state(api.world.core) == before
    mission = httpx.get(f"{api.base}/mission", timeout=10).raise_for_status().json()
    assert mission["state"] == "paused"
    print(f"\nfuzz: {api.requests} HTTP requests reached the app ({generated} schemathesis cases, {hostile} hostile "
          f"cases, {raw} raw attacks); statuses {dict(sorted(api.tally.items()))}")
    record_property("bad_http_requests", api.requests)
