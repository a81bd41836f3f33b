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

Contacts are not forever, as a costmap's obstacle layer clears what later evidence contradicts: a disc is
forgotten ``ttl_s`` after it was last confirmed (a robot stuck there again marks it again), and at once
when a robot's reported pose stands on it (it was passable after all). Why: a robot grazing a doorway's
frame twice from the same spot marked the doorway shut for the rest of the mission; in one quick-suite
run (small seed 1) the marks split the map in two and two robots waited 3 minutes in a part where
nothing was left to do while the other two worked through every new task.
"""

from __future__ import annotations

import numpy as np

from ..planning.polylines import project_on_segments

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
    t, dist = project_on_segments(p.reshape(1, 2), a, seg)
    k = int(np.argmin(dist[0]))
    if k == len(seg) - 1 and t[0, k] >= 1.0 - 1e-6:
        return None  # it got to the end: nothing ahead to have hit
    return p + seg[k] / lengths[k] * ahead_m


class Bumps:
    """The contacts of a mission: (x, y, radius) discs, bounded, one per spot, each with the time it was
    last confirmed.

    A single failure is not trusted: a robot clipping a door frame once would otherwise close the door
    for good (that ended one of our exploration-only missions at 75 % explored). A contact becomes an
    obstacle when the robot fails again from within ``confirm_m`` of where it stood the first time — a
    robot stuck against something it cannot see — and both spots are marked then.
    """

    def __init__(self, discs: np.ndarray | list[list[float]] | None = None, confirm_m: float = 0.25,
                 ttl_s: float = float("inf"), now: float = 0.0) -> None:
        """``discs`` rows are (x, y, radius) or (x, y, radius, last confirmed); rows without a time (an
        older store) count as confirmed at ``now``."""
        rows = np.asarray(discs if discs is not None and len(discs) else np.zeros((0, 4)), dtype=np.float64)
        if rows.ndim != 2 or rows.shape[1] not in (3, 4):
            raise ValueError(f"bump discs must be rows of (x, y, radius[, time]), got shape {rows.shape}")
        if rows.shape[1] == 3:
            rows = np.column_stack([rows, np.full(len(rows), float(now))])
        self.discs = rows[:, :3].copy()
        self.stamps = rows[:, 3].copy()
        if not ttl_s > 0:
            raise ValueError(f"bump ttl_s must be > 0 (inf: never forget), got {ttl_s!r}")
        self.confirm_m = confirm_m
        self.ttl_s = float(ttl_s)
        self._first: list[tuple[np.ndarray, np.ndarray]] = []  # unconfirmed (where it stood, the spot)

    def contact(self, robot_xy: np.ndarray, spot: np.ndarray, now: float = 0.0) -> list[np.ndarray]:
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
        return [p for p in spots if self.add(p, now=now)]

    def add(self, xy: np.ndarray, radius: float = BUMP_RADIUS_M, now: float = 0.0) -> bool:
        """Mark an obstacle disc; False when one already covers the spot (its time is renewed then) or
        the store is full."""
        xy = np.asarray(xy, dtype=np.float64).reshape(2)
        if not np.all(np.isfinite(xy)) or len(self.discs) >= MAX_BUMPS:
            return False
        if len(self.discs):
            d = np.hypot(*(self.discs[:, :2] - xy).T)
            if np.min(d) < radius:
                self.stamps[d < radius] = max(float(now), float(np.max(self.stamps[d < radius])))
                return False
        self.discs = np.vstack([self.discs, [xy[0], xy[1], radius]])
        self.stamps = np.append(self.stamps, float(now))
        return True

    def expire(self, now: float) -> int:
        """Forget discs not confirmed for ``ttl_s``; how many went."""
        keep = now - self.stamps <= self.ttl_s
        return self._keep(keep)

    def clear_at(self, xy: np.ndarray) -> int:
        """Forget the discs a robot stands on (centre within the disc): the spot was passable. How many."""
        pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if not len(self.discs) or not len(pts):
            return 0
        d = np.hypot(self.discs[:, None, 0] - pts[None, :, 0], self.discs[:, None, 1] - pts[None, :, 1])
        return self._keep(~np.any(d <= self.discs[:, 2:3], axis=1))

    def _keep(self, keep: np.ndarray) -> int:
        gone = int(len(keep) - np.count_nonzero(keep))
        if gone:
            self.discs, self.stamps = self.discs[keep], self.stamps[keep]
        return gone

    def __len__(self) -> int:
        return len(self.discs)

    def to_json(self) -> list[list[float]]:
        return [[*(round(float(v), 4) for v in d), round(float(t), 3)] for d, t in zip(self.discs, self.stamps, strict=True)]
