"""The REST side of the fuzz: a real uvicorn server over the fuzz mission, and hostile request parts.

``RequestTally`` counts, inside the server, every request that reached the application and the status
it got (a 5xx is counted even when the route raised), so the figures do not rely on the client.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from hypothesis import strategies as st

from center.api import ApiServer, create_app
from center.runtime import ServiceBackend
from sim_agents.lockstep import LockstepWorld

from .bad_messages import ILLEGAL_IDS
from .harness import free_port

TOKEN = "fuzz-Token-3c9e1f5a"
"""The API token of the fuzz server; no request the fuzz makes may carry it in a valid form."""
STREAMS = {"/events"}
"""Server-sent-event streams never end by themselves: probed with bad parameters only (fast 422s)."""


class RequestTally:
    """Pure ASGI middleware: counts requests and response statuses as the server saw them."""

    def __init__(self, app: Any, tally: Counter[int]) -> None:
        self.app = app
        self.tally = tally

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        status: dict[str, int] = {}

        async def tap(message: Any) -> None:
            if message["type"] == "http.response.start":
                status["code"] = int(message["status"])
            await send(message)

        try:
            await self.app(scope, receive, tap)
        except Exception:
            self.tally[500] += 1
            raise
        self.tally[status.get("code", 0)] += 1


@dataclass
class FuzzApi:
    """The API of the fuzz mission on an ephemeral loopback port (with the token ``TOKEN``)."""

    world: LockstepWorld
    tally: Counter[int] = field(default_factory=Counter)

    def __post_init__(self) -> None:
        app = create_app(ServiceBackend(self.world.service), TOKEN)
        app.add_middleware(RequestTally, tally=self.tally)
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.server = ApiServer(app, "127.0.0.1", self.port)
        self.server.start()

    @property
    def requests(self) -> int:
        return sum(self.tally.values())

    @property
    def server_errors(self) -> int:
        return sum(n for code, n in self.tally.items() if code >= 500 or code == 0)

    def close(self) -> None:
        self.server.stop()


def _is_valid_auth(value: str) -> bool:
    """What ``require_token`` would accept (after the server strips surrounding whitespace)."""
    scheme, _, given = value.strip().partition(" ")
    return scheme.lower() == "bearer" and given == TOKEN


_near_misses = [
    "", "Bearer", "Bearer ", f"Bearer {TOKEN}x", f"Bearer {TOKEN[:-1]}", f"Bearer {TOKEN.upper()}",
    f"Bearer {TOKEN.lower()}", f"Bearer  {TOKEN}", f"Token {TOKEN}", TOKEN, f"Basic {TOKEN}",
    f"Bearer {TOKEN},Bearer {TOKEN}", f"Bearer {TOKEN * 2}", f"Bearer {TOKEN} {TOKEN}", "Bearer null",
    "Bearer undefined", "Bearer *", "Bearer ' OR 1=1 --", "Basic dXNlcjpwYXNz", "Bearer " + "x" * 4000,
]
bad_tokens = st.one_of(
    st.sampled_from(_near_misses),
    st.text(st.characters(min_codepoint=0x21, max_codepoint=0x7E), max_size=80).map(lambda s: f"Bearer {s}"),
    st.text(st.characters(min_codepoint=0x21, max_codepoint=0x7E), max_size=40),
).filter(lambda v: not _is_valid_auth(v))
"""Authorization headers that look like, but are not, the right bearer token (printable ASCII)."""

def _one_segment(s: str) -> bool:
    return bool(s) and s not in (".", "..") and "/" not in s


bad_path_ids = st.one_of(
    st.sampled_from([i for i in ILLEGAL_IDS if _one_segment(i)]
                    + ["r0", "r1", "ghost", "%2F", "r0%00", "r0?x=1", "r0#frag", "-1", "0", "null", "x" * 2000, "r0;drop", "..."]),
    st.text(max_size=60).filter(_one_segment),
)
"""Path parameters: wildcards, unicode, control and URL characters, very long ids (and the real robots).

Sent percent-encoded, so the server sees exactly these strings. Only what stays one path segment: a
"/" (even encoded: the server routes on the decoded path), an empty id, "." or ".." would address
another route (``/robots/`` redirects to ``/robots``); the raw attacks send those as such.
"""

junk_query = st.dictionaries(st.text(st.characters(min_codepoint=0x21, max_codepoint=0x7E), min_size=1, max_size=8),
                             st.text(max_size=20), max_size=3)
"""Undeclared query parameters (the API must ignore them)."""
