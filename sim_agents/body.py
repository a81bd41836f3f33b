"""A deterministic differential-drive robot body on the plane, driven by simulated time.

Why a kinematic model: the planner/assignment logic under test cares about *when* a robot gets where
(travel time = path length / speed + in-place turning time) and that it never passes through obstacles,
not about wheel dynamics. The model is a unicycle executed as **rotate-then-translate**:

* for each waypoint, first turn in place toward it at ``angular_speed`` (if the heading error exceeds
  ``heading_tolerance_deg``, default 5 deg; smaller errors are absorbed instantly, as a unicycle would
  steer them out while driving), then drive straight to it at the commanded speed;
* after the last waypoint, turn in place to ``final_heading`` (if given), then report "arrived".

Turning in place never collides (the footprint is a disc). While driving, every intermediate position is
checked with the ``collision_free`` callable at sub-steps of at most ``max_check_step_m`` (0.05 m); the
body stops at the last free sub-step before a blocked one, clears its queue and reports "blocked".
Mode switches (arm tuck/untuck) keep the body busy for ``mode_switch_s`` with no motion; queued motion
resumes afterwards.

Other robots (``others``, optional): discs the body may not drive into. A sub-step that would bring it
closer to another body than the two radii is not taken; the body holds where it is (as a robot's local
planner stops for a moving obstacle) for up to that body's patience, then stops and reports "blocked".
Moves that take it away from a body it already overlaps are allowed, so that overlapping bodies part.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from sim_agents.params import BodySpec

__all__ = ["DiffDriveBody", "MotionReport", "Mode", "MotionStatus", "wrap_angle"]

Mode = Literal["explorer", "reconstructor"]
MotionStatus = Literal["idle", "moving", "switching", "arrived", "blocked"]
_MODES = ("explorer", "reconstructor")
_EPS = 1e-9
Others = Callable[[], np.ndarray]
"""(k, 4) rows (x, y, radius, patience_s) of the other robots' bodies: how long to wait behind each."""


def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class MotionReport:
    """Result of one :meth:`DiffDriveBody.advance` call.

    ``status`` is "arrived"/"blocked" in the call where that happened, "moving" or "switching" while work
    remains, and "idle" when nothing was queued. ``active_s`` is the part of ``dt`` spent turning,
    driving or switching (the rest was idle), so summing it gives exact execution times.
    """

    distance: float
    status: MotionStatus
    active_s: float
    rotated: float = 0.0


@dataclass
class _Goto:
    xy: np.ndarray
    speed: float
    turning: bool = False  # a started in-place turn is finished exactly, even below the tolerance


@dataclass
class _RotateTo:
    theta: float


@dataclass
class _RotateBy:
    remaining: float  # signed radians still to turn


_Command = _Goto | _RotateTo | _RotateBy


class DiffDriveBody:
    """Kinematic differential-drive body (see module docstring for the model).

    ``collision_free(xy: (N, 2)) -> bool (N,)`` says whether the robot *centre* may be at each position
    (the ground-truth grid's ``is_collision_free`` already accounts for the radius). New commands
    (:meth:`follow`, :meth:`rotate_to`, :meth:`turn_around`) replace whatever was queued.
    """

    def __init__(
        self,
        spec: BodySpec,
        collision_free: Callable[[np.ndarray], np.ndarray],
        pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        mode: Mode = "explorer",
        max_check_step_m: float = 0.05,
        others: Others | None = None,
    ) -> None:
        if mode not in _MODES:
            raise ValueError(f"mode must be one of {_MODES}, got {mode!r}")
        if not (math.isfinite(max_check_step_m) and max_check_step_m > 0.0):
            raise ValueError(f"max_check_step_m must be > 0, got {max_check_step_m!r}")
        x, y, th = (float(v) for v in pose)
        if not all(math.isfinite(v) for v in (x, y, th)):
            raise ValueError(f"pose must be finite, got {pose!r}")
        self._spec = spec
        self._free = collision_free
        self._others = others
        self._held_s = 0.0  # how long it has been waiting behind another body
        self.held_total_s = 0.0
        """Seconds spent waiting behind other bodies, over the body's life (a figure of interference)."""
        self.turning_total_s = 0.0
        """Seconds spent turning in place, over the body's life: toward a waypoint, to a final heading, or
        all round (the planners price metres, not turns; small seed 0 turned for 29 % of Ours' robot time)."""
        self._x, self._y, self._th = x, y, wrap_angle(th)
        self._mode: Mode = mode
        self._step = float(max_check_step_m)
        self._queue: list[_Command] = []
        self._busy_s = 0.0
        self._odometer = 0.0
        self._time = 0.0
        self._status: MotionStatus = "idle"
        self._outcome: MotionStatus | None = None

    # ----------------------------------------------------------------------------------- properties
    @property
    def spec(self) -> BodySpec:
        return self._spec

    @property
    def pose(self) -> tuple[float, float, float]:
        """(x, y, theta) with theta in [-pi, pi)."""
        return self._x, self._y, self._th

    @property
    def mode(self) -> Mode:
        return self._mode

    @property
    def busy(self) -> bool:
        """True while switching modes or while any motion is queued."""
        return self._busy_s > 0.0 or bool(self._queue)

    @property
    def motion_queued(self) -> bool:
        """True while motion is queued (running, or waiting for a mode switch to end)."""
        return bool(self._queue)

    @property
    def switching_remaining_s(self) -> float:
        return self._busy_s

    @property
    def status(self) -> MotionStatus:
        """Status of the last :meth:`advance` ("idle" before any)."""
        return self._status

    @property
    def last_outcome(self) -> MotionStatus | None:
        """Sticky "arrived"/"blocked" of the last finished command (None if none finished since the last
        new command), so callers that miss the event in a report can still read it."""
        return self._outcome

    @property
    def distance_travelled(self) -> float:
        """Odometer: total linear distance driven (m)."""
        return self._odometer

    @property
    def sim_time(self) -> float:
        """Sum of all ``dt`` passed to :meth:`advance`."""
        return self._time

    # ------------------------------------------------------------------------------------- commands
    def follow(
        self, waypoints: np.ndarray, speed: float | None = None, final_heading: float | None = None
    ) -> None:
        """Queue a polyline path (N, 2) (the current position is the implicit start). ``speed`` defaults
        to the current mode's speed."""
        wp = np.asarray(waypoints, dtype=np.float64)
        if wp.ndim == 1 and wp.size == 2:
            wp = wp.reshape(1, 2)
        if wp.ndim != 2 or wp.shape[1] != 2 or not np.all(np.isfinite(wp)):
            raise ValueError(f"waypoints must be a finite (N, 2) array, got shape {wp.shape}")
        v = self._spec.speed_for_mode(self._mode) if speed is None else float(speed)
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"speed must be > 0 and finite, got {speed!r}")
        if final_heading is not None and not math.isfinite(final_heading):
            raise ValueError(f"final_heading must be finite or None, got {final_heading!r}")
        queue: list[_Command] = [_Goto(p.copy(), v) for p in wp]
        if final_heading is not None:
            queue.append(_RotateTo(float(final_heading)))
        self._set_queue(queue)

    def rotate_to(self, theta: float) -> None:
        """Turn in place to absolute heading ``theta`` (shortest way)."""
        if not math.isfinite(theta):
            raise ValueError(f"theta must be finite, got {theta!r}")
        self._set_queue([_RotateTo(float(theta))])

    def turn_around(self) -> None:
        """A full 360 deg in-place turn (counter-clockwise), e.g. for a lidar/camera panorama."""
        self._set_queue([_RotateBy(2.0 * math.pi)])

    def stop(self) -> None:
        """Drop all queued motion (a running mode switch still completes)."""
        self._set_queue([])

    def set_mode(self, mode: Mode) -> float:
        """Switch mode; returns the seconds it takes (0 if already in ``mode``). During the switch
        :meth:`advance` makes no motion; queued motion then continues at its commanded speed."""
        if mode not in _MODES:
            raise ValueError(f"mode must be one of {_MODES}, got {mode!r}")
        if mode == self._mode:
            return 0.0
        self._mode = mode
        self._busy_s += self._spec.mode_switch_s
        return self._spec.mode_switch_s

    def _set_queue(self, queue: list[_Command]) -> None:
        self._queue = queue
        self._outcome = None
        self._held_s = 0.0

    # ------------------------------------------------------------------------------------ simulation
    def advance(self, dt: float) -> MotionReport:
        """Simulate ``dt`` seconds; see the module docstring for the motion model."""
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        self._time += dt
        left = dt
        dist = 0.0
        rotated = 0.0
        outcome: MotionStatus | None = None
        if self._busy_s > 0.0:
            used = min(self._busy_s, left)
            self._busy_s -= used
            left -= used
            if self._busy_s <= _EPS:
                self._busy_s = 0.0
        while left > _EPS and self._busy_s == 0.0 and self._queue:
            cmd = self._queue[0]
            if isinstance(cmd, _Goto):
                used, d, r, done, blocked = self._step_goto(cmd, left)
                dist += d
                rotated += r
            else:
                used, r, done = self._step_rotate(cmd, left)
                rotated += r
                blocked = False
            left -= used
            if blocked:
                self._queue.clear()
                outcome = "blocked"
                break
            if done:
                self._queue.pop(0)
                if not self._queue:
                    outcome = "arrived"
        self._odometer += dist
        if outcome is not None:
            status: MotionStatus = outcome
            self._outcome = outcome
        elif self._busy_s > 0.0:
            status = "switching"
        elif self._queue:
            status = "moving"
        else:
            status = "idle"
        self._status = status
        return MotionReport(distance=dist, status=status, active_s=dt - max(left, 0.0), rotated=rotated)

    def _turn(self, delta: float, budget: float) -> tuple[float, float, bool]:
        """Turn by up to ``delta`` (signed) within ``budget`` seconds -> (time used, turned, done)."""
        w = self._spec.angular_speed
        need = abs(delta) / w
        if need <= budget + _EPS:
            self._th = wrap_angle(self._th + delta)
            self.turning_total_s += need
            return need, delta, True
        turned = math.copysign(budget * w, delta)
        self._th = wrap_angle(self._th + turned)
        self.turning_total_s += budget
        return budget, turned, False

    def _step_rotate(self, cmd: _RotateTo | _RotateBy, budget: float) -> tuple[float, float, bool]:
        if isinstance(cmd, _RotateTo):
            delta = wrap_angle(cmd.theta - self._th)
            used, turned, done = self._turn(delta, budget)
            if done:
                self._th = wrap_angle(cmd.theta)
            return used, abs(turned), done
        used, turned, done = self._turn(cmd.remaining, budget)
        cmd.remaining = 0.0 if done else cmd.remaining - turned
        return used, abs(turned), done

    def _held_at(self, pts: np.ndarray) -> tuple[int, float] | None:
        """(first sub-step that drives into another body, the patience for that body), or None."""
        if self._others is None:
            return None
        bodies = np.asarray(self._others(), dtype=np.float64).reshape(-1, 4)
        if not len(bodies):
            return None
        reach = bodies[:, 2] + self._spec.radius
        now = np.hypot(bodies[:, 0] - self._x, bodies[:, 1] - self._y)
        d = np.hypot(pts[:, None, 0] - bodies[None, :, 0], pts[:, None, 1] - bodies[None, :, 1])
        into = (d < reach[None, :]) & (d < now[None, :] - _EPS)
        if not into.any():
            return None
        k = int(np.argmax(into.any(axis=1)))
        return k, float(bodies[into[k], 3].min())

    def _step_goto(self, cmd: _Goto, budget: float) -> tuple[float, float, float, bool, bool]:
        """-> (time used, distance, rotation, done, blocked)."""
        dx, dy = cmd.xy[0] - self._x, cmd.xy[1] - self._y
        length = math.hypot(dx, dy)
        if length <= _EPS:
            self._x, self._y = float(cmd.xy[0]), float(cmd.xy[1])
            return 0.0, 0.0, 0.0, True, False
        bearing = math.atan2(dy, dx)
        err = wrap_angle(bearing - self._th)
        used = 0.0
        rotated = 0.0
        if cmd.turning or abs(err) > math.radians(self._spec.heading_tolerance_deg):
            used, turned, done = self._turn(err, budget)
            rotated = abs(turned)
            cmd.turning = not done
            if not done:
                return used, 0.0, rotated, False, False
        self._th = bearing
        drive_budget = budget - used
        if drive_budget <= _EPS:
            return used, 0.0, rotated, False, False
        go = min(length, drive_budget * cmd.speed)
        n = max(1, math.ceil(go / self._step - 1e-9))
        s = np.linspace(go / n, go, n)
        ux, uy = dx / length, dy / length
        pts = np.column_stack([self._x + ux * s, self._y + uy * s])
        free = np.asarray(self._free(pts), dtype=bool).reshape(-1)
        if free.shape[0] != n:
            raise ValueError(f"collision_free returned {free.shape[0]} values for {n} positions")
        held = self._held_at(pts)
        if held is not None and (free.all() or held[0] < int(np.argmin(free))):
            k, patience = held
            moved = float(s[k - 1]) if k > 0 else 0.0
            if k > 0:
                self._x, self._y = float(pts[k - 1, 0]), float(pts[k - 1, 1])
                self._held_s = 0.0
            wait = budget - used - moved / cmd.speed
            self._held_s += wait
            self.held_total_s += wait
            if self._held_s >= patience - _EPS:
                self._held_s = 0.0
                return budget, moved, rotated, False, True
            return budget, moved, rotated, False, False
        self._held_s = 0.0
        if not free.all():
            k = int(np.argmin(free))  # first blocked sub-step
            moved = float(s[k - 1]) if k > 0 else 0.0
            if k > 0:
                self._x, self._y = float(pts[k - 1, 0]), float(pts[k - 1, 1])
            return used + moved / cmd.speed, moved, rotated, False, True
        if go >= length - _EPS:
            self._x, self._y = float(cmd.xy[0]), float(cmd.xy[1])
            return used + length / cmd.speed, length, rotated, True, False
        self._x, self._y = float(pts[-1, 0]), float(pts[-1, 1])
        return budget, go, rotated, False, False
