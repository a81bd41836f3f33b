"""The web monitor: the page at ``/``, its static files, the live stream ``/events`` and ``/map/grid``.

The stream is server-sent events: one ``snapshot`` event every ``period_s`` carrying the mission now and
what changed since the client's previous frame. Each frame is built on a worker thread (the backend
takes the service lock, which a planning round may hold for a while: the event loop must not wait on
it), and the generator ends when the client goes away or the server stops.
"""

from __future__ import annotations

import asyncio
import functools
import threading
from collections.abc import AsyncIterator
from importlib import resources
from typing import Annotated

from fastapi import APIRouter, Header, Query, Request
from fastapi.responses import HTMLResponse, StreamingResponse
from starlette.concurrency import run_in_threadpool

from .deps import MissionBackend, MissionDep
from .models import MapGridOut, MonitorSnapshotOut

router = APIRouter()
STATIC_PACKAGE = (__package__ or "center.api", "static")
"""Where the page's files live: package data of ``center.api``, so a wheel install serves them too."""


@functools.cache
def _index_html() -> str:
    return (resources.files(STATIC_PACKAGE[0]) / STATIC_PACKAGE[1] / "index.html").read_text("utf-8")


@router.get("/", response_class=HTMLResponse, summary="The live web monitor (open it in a browser)")
def get_index() -> HTMLResponse:
    return HTMLResponse(_index_html(), headers={"Cache-Control": "no-cache"})


@router.get("/map/grid", response_model=MapGridOut, summary="The occupancy grid as base64 uint8 cells")
def get_map_grid(backend: MissionDep) -> dict[str, object]:
    return backend.map_grid()


def _frame(backend: MissionBackend, events_after: int, trail_from: dict[str, int]) -> tuple[str, int, dict[str, int]]:
    """One SSE message, the new event cursor and the new trail cursors (runs on a worker thread)."""
    snap = MonitorSnapshotOut.model_validate(backend.monitor_snapshot(events_after, trail_from))
    data = snap.model_dump_json()
    return (f"id: {snap.seq}\nevent: snapshot\ndata: {data}\n\n", snap.seq,
            {r.id: r.trail_len for r in snap.robots})


async def _stream(request: Request, backend: MissionBackend, period_s: float, events_after: int,
                  stopping: threading.Event) -> AsyncIterator[str]:
    trail_from: dict[str, int] = {}
    yield "retry: 2000\n\n"
    while not stopping.is_set() and not await request.is_disconnected():
        message, events_after, trail_from = await run_in_threadpool(_frame, backend, events_after, trail_from)
        yield message
        await asyncio.sleep(period_s)


def _last_id(value: str | None) -> int:
    try:
        return max(0, int(value or 0))
    except ValueError:
        return 0


@router.get("/events", response_class=StreamingResponse, summary="Live mission snapshots (server-sent events)",
            responses={200: {"content": {"text/event-stream": {}},
                             "description": "``snapshot`` events, each data a MonitorSnapshotOut JSON"}})
async def get_events(request: Request, backend: MissionDep,
                     period_s: Annotated[float, Query(ge=0.1, le=10.0)] = 0.3,
                     last_event_id: Annotated[str | None, Header()] = None) -> StreamingResponse:
    stopping: threading.Event = request.app.state.stopping
    return StreamingResponse(
        _stream(request, backend, period_s, _last_id(last_event_id), stopping),
        media_type="text/event-stream",
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )


__all__ = ["STATIC_PACKAGE", "router"]
