"""REST routes: mission, robots, objects, map, metrics; pause/resume/abort behind a bearer token."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException, Response

from .deps import AuthDep, MissionDep
from .models import CommandOut, MissionOut, ObjectOut, RobotOut

router = APIRouter()


@router.get("/mission", response_model=MissionOut, summary="Mission state, sim time and every robot")
def get_mission(backend: MissionDep) -> dict[str, Any]:
    return backend.mission_view()


@router.get("/robots", response_model=list[RobotOut], summary="Every robot: pose, mode, path, progress")
def get_robots(backend: MissionDep) -> list[dict[str, Any]]:
    return list(backend.mission_view()["robots"])


@router.get("/robots/{robot_id}", response_model=RobotOut, responses={404: {"description": "unknown robot"}})
def get_robot(robot_id: str, backend: MissionDep) -> dict[str, Any]:
    for robot in backend.mission_view()["robots"]:
        if robot["id"] == robot_id:
            return dict(robot)
    raise HTTPException(404, f"unknown robot {robot_id!r}")


@router.get("/objects", response_model=list[ObjectOut], summary="Object instances found so far")
def get_objects(backend: MissionDep) -> list[dict[str, Any]]:
    return backend.objects()


@router.get("/metrics", summary="The figures of metrics.json, live, plus message counters")
def get_metrics(backend: MissionDep) -> dict[str, Any]:
    return backend.metrics()


@router.get("/map.png", response_class=Response, summary="The occupancy map with paths and tasks",
            responses={200: {"content": {"image/png": {}}}})
def get_map(backend: MissionDep) -> Response:
    return Response(content=backend.map_png(), media_type="image/png")


@router.post("/mission/{action}", response_model=CommandOut, responses={401: {}, 403: {}, 404: {}})
def post_command(action: str, backend: MissionDep, _auth: AuthDep) -> dict[str, str]:
    if action not in ("pause", "resume", "abort"):
        raise HTTPException(404, f"unknown command {action!r}")
    return {"state": backend.command(action)}
