"""Simulation clocks.

Why a protocol: the same agent/center code must run both in lockstep tests (a :class:`VirtualClock`
that only moves when the harness says so, making runs reproducible and instant) and in soft real time
(a :class:`ScaledWallClock`, where sim time runs ``time_scale`` times faster than the wall clock so that
asynchronous robots interleave as they would on hardware, only quicker).
"""

from __future__ import annotations

import math
import threading
import time
from typing import Protocol, runtime_checkable

__all__ = ["Clock", "VirtualClock", "ScaledWallClock"]


@runtime_checkable
class Clock(Protocol):
    """Source of simulated time in seconds."""

    def now(self) -> float:
        """Current simulated time (s)."""
        ...

    def sleep_until(self, t: float) -> None:
        """Return once simulated time has reached ``t`` (immediately if it already has)."""
        ...


class VirtualClock:
    """Caller-driven clock for lockstep simulation: time only moves via :meth:`advance` /
    :meth:`sleep_until` (which jumps straight to ``t``). Time never goes backwards. Thread-safe."""

    def __init__(self, start: float = 0.0) -> None:
        if not math.isfinite(start):
            raise ValueError(f"start must be finite, got {start!r}")
        self._t = float(start)
        self._lock = threading.Lock()

    def now(self) -> float:
        with self._lock:
            return self._t

    def advance(self, dt: float) -> float:
        """Move time forward by ``dt >= 0`` seconds; returns the new time."""
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        with self._lock:
            self._t += dt
            return self._t

    def sleep_until(self, t: float) -> None:
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        with self._lock:
            self._t = max(self._t, float(t))


class ScaledWallClock:
    """Sim time = ``start + time_scale * (wall seconds since construction)``, using ``time.monotonic``.

    ``sleep_until(t)`` sleeps the wall time needed for sim time to reach ``t``.
    """

    def __init__(self, time_scale: float = 1.0, start: float = 0.0) -> None:
        if isinstance(time_scale, bool) or not (math.isfinite(time_scale) and time_scale > 0.0):
            raise ValueError(f"time_scale must be > 0 and finite, got {time_scale!r}")
        if not math.isfinite(start):
            raise ValueError(f"start must be finite, got {start!r}")
        self._scale = float(time_scale)
        self._start = float(start)
        self._wall0 = time.monotonic()

    @property
    def time_scale(self) -> float:
        return self._scale

    def now(self) -> float:
        return self._start + self._scale * (time.monotonic() - self._wall0)

    def sleep_until(self, t: float) -> None:
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        while True:
            remaining = (t - self.now()) / self._scale
            if remaining <= 0.0:
                return
            time.sleep(remaining)
