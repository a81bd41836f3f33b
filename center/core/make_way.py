"""Giving way: where a robot that stands in another robot's way should step aside to.

Why: robots are bodies. Two that meet in a doorway, or a robot that finished its path and stands in a
passage another robot's route goes through, stop each other; the one that stopped fails its task and is
routed again, the same way, until the other moves. The center knows both robots' poses and routes, so it
sends the one that should give way (the idle one, or the one later in the roster) to the nearest spot it
can reach that keeps clear of the other's way, and the other goes on. (A navigation stack's local
planner does the same on one robot with less knowledge: it waits, backs up, or replans around a body.)
"""

from __future__ import annotations

import numpy as np

from center.planning.grid_paths import PlanningGrid
from center.planning.polylines import distance_to_polyline

__all__ = ["make_way_spot"]


def make_way_spot(planning: PlanningGrid, robot_xy: np.ndarray, way: np.ndarray, clearance: float,
                  max_travel_m: float = 4.0) -> np.ndarray | None:
    """The cell nearest (by travel) to ``robot_xy`` whose centre keeps ``clearance`` from the polyline
    ``way`` (the other robot's position and the route it is on), within ``max_travel_m``; None if there
    is none (the robot is at a dead end the other must pass: it stays)."""
    field = planning.distance_field(np.asarray(robot_xy, dtype=np.float64).reshape(1, 2))
    cells = planning.node_cells
    travel = field[cells[:, 0], cells[:, 1]]
    near = np.flatnonzero(np.isfinite(travel) & (travel <= max_travel_m))
    if near.size == 0:
        return None
    xy = planning.node_xy(near)
    clear = distance_to_polyline(xy, way) >= clearance
    if not clear.any():
        return None
    best = near[clear][int(np.argmin(travel[near[clear]]))]
    return planning.node_xy(np.array([best]))[0]
