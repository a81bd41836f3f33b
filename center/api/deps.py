"""Shared resources of the routes, as ``Annotated[..., Depends()]`` aliases."""

from __future__ import annotations

import secrets
from typing import Annotated, Any, Protocol

from fastapi import Depends, Header, HTTPException, Request, status


class MissionBackend(Protocol):
    """What the API needs from the running center (implemented by ``center.runtime.CenterRuntime``)."""

    def mission_view(self) -> dict[str, Any]: ...
    def metrics(self) -> dict[str, Any]: ...
    def map_png(self) -> bytes: ...
    def objects(self) -> list[dict[str, Any]]: ...
    def command(self, action: str) -> str: ...
    def monitor_snapshot(self, events_after: int = 0, trail_from: dict[str, int] | None = None) -> dict[str, Any]:
        """A ``MonitorSnapshotOut``: events numbered above ``events_after``, trail points from ``trail_from``."""
        ...
    def map_grid(self) -> dict[str, Any]:
        """A ``MapGridOut``: the known part of the occupancy grid."""
        ...


def get_backend(request: Request) -> MissionBackend:
    return request.app.state.backend  # type: ignore[no-any-return]


MissionDep = Annotated[MissionBackend, Depends(get_backend)]


def require_token(request: Request, authorization: Annotated[str | None, Header()] = None) -> None:
    """Calls that change the mission need ``Authorization: Bearer <token>`` from the settings."""
    token: str | None = request.app.state.token
    if not token:
        raise HTTPException(status.HTTP_403_FORBIDDEN, "mission control is disabled: no API token configured")
    scheme, _, given = (authorization or "").partition(" ")
    if scheme.lower() != "bearer" or not secrets.compare_digest(given.encode(), token.encode()):
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "missing or wrong bearer token",
                            headers={"WWW-Authenticate": "Bearer"})


AuthDep = Annotated[None, Depends(require_token)]
