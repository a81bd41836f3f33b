"""Obstacles a robot ran into that no sensor mapped: remembered so that routes stop going through them.

Why: the occupancy map is built from what the lidar (a plane 0.3 m up) and the depth cameras see. A low
table top between the lidar's plane and the robot's height, seen by no camera (NoEx's robots carry only
the hand camera; a real robot's camera may be tilted up), is free floor on the map — and the simulated
body (like a real base's bumper or local planner) stops against it and reports the task failed. Without
memory the planner routes the next task through the same spot; one robot in our runs failed 75 tasks in
a row there, and the failures gave up every frontier, ending the mission at 82 % explored. ROS's
navigation stack keeps such contacts in a costmap layer; we keep confirmed ones (``Bumps``) as small discs
marked occupied in the planning snapshots (``WorldMap.snapshot``), placed just ahead of where the robot
stopped along the failed route. The round that decides the mission's end plans without them: a wrong
contact may slow a mission down but never ends it.
"""

from __future__ import annotations

import numpy as np

BUMP_RADIUS_M = 0.1
"""Radius of the disc marked occupied for one contact (the planner inflates it by the robot radius)."""
MAX_BUMPS = 2000


def bump_point(route: np.ndarray, xy: np.ndarray, ahead_m: float) -> np.ndarray | None:
    """Where a robot standing at ``xy`` on a ``route`` (N, 2) it failed to follow most likely touched:
    ``ahead_m`` along the direction of the route segment nearest to it. None for a route of no length
    or a robot already at the route's end."""
    pts = np.asarray(route, dtype=np.float64).reshape(-1, 2)
    p = np.asarray(xy, dtype=np.float64).reshape(2)
    if len(pts) == 1:
        pts = np.vstack([p, pts])
    seg = np.diff(pts, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    keep = lengths > 1e-6
    if not keep.any():
        return None
    a, seg, lengths = pts[:-1][keep], seg[keep], lengths[keep]
    t = np.clip(np.einsum("ij,ij->i", p - a, seg) / lengths**2, 0.0, 1.0)
    dist = np.linalg.norm(a + t[:, None] * seg - p, axis=1)
    k = int(np.argmin(dist))
    if k == len(seg) - 1 and t[k] >= 1.0 - 1e-6:
        return None  # it got to the end: nothing ahead to have hit
    return p + seg[k] / lengths[k] * ahead_m


class Bumps:
    """The contacts of a mission: (x, y, radius) discs, bounded, one per spot.

    A single failure is not trusted: a robot clipping a door frame once would otherwise close the door
    for good (that ended one of our exploration-only missions at 75 % explored). A contact becomes an
    obstacle when the robot fails again from within ``confirm_m`` of where it stood the first time — a
    robot stuck against something it cannot see — and both spots are marked then.
    """

    def __init__(self, discs: np.ndarray | list[list[float]] | None = None, confirm_m: float = 0.25) -> None:
        self.discs = np.asarray(discs if discs is not None else np.zeros((0, 3)), dtype=np.float64).reshape(-1, 3)
        self.confirm_m = confirm_m
        self._first: list[tuple[np.ndarray, np.ndarray]] = []  # unconfirmed (where it stood, the spot)

    def contact(self, robot_xy: np.ndarray, spot: np.ndarray) -> list[np.ndarray]:
        """A robot at ``robot_xy`` stopped against ``spot``: the spots this marks as obstacles (none for a
        first failure from a place)."""
        robot_xy = np.asarray(robot_xy, dtype=np.float64).reshape(2)
        spot = np.asarray(spot, dtype=np.float64).reshape(2)
        if not (np.all(np.isfinite(robot_xy)) and np.all(np.isfinite(spot))):
            return []
        near = [k for k, (at, _) in enumerate(self._first) if np.hypot(*(at - robot_xy)) <= self.confirm_m]
        if not near:
            self._first = (self._first + [(robot_xy, spot)])[-MAX_BUMPS:]
            return []
        spots = [self._first[k][1] for k in near] + [spot]
        self._first = [c for k, c in enumerate(self._first) if k not in near]
        return [p for p in spots if self.add(p)]

    def add(self, xy: np.ndarray, radius: float = BUMP_RADIUS_M) -> bool:
        """Mark an obstacle disc; False when one already covers the spot (or the store is full)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(2)
        if not np.all(np.isfinite(xy)) or len(self.discs) >= MAX_BUMPS:
            return False
        if len(self.discs) and np.min(np.hypot(*(self.discs[:, :2] - xy).T)) < radius:
            return False
        self.discs = np.vstack([self.discs, [xy[0], xy[1], radius]])
        return True

    def __len__(self) -> int:
        return len(self.discs)

    def to_json(self) -> list[list[float]]:
        return [[round(float(v), 4) for v in d] for d in self.discs]
