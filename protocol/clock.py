"""Mission time shared by every process of a run: simulated seconds since a common wall-clock epoch.

All processes of a distributed run are given the same ``epoch`` (unix seconds) and ``time_scale``, so
the stamps they put on messages agree without any clock-sync protocol. Real robots use scale 1.
"""

from __future__ import annotations

import math
import time


class MissionClock:
    def __init__(self, epoch: float | None = None, time_scale: float = 1.0) -> None:
        if not (math.isfinite(time_scale) and time_scale > 0):
            raise ValueError(f"time_scale must be a positive finite number, got {time_scale!r}")
        self.epoch = time.time() if epoch is None else float(epoch)
        self.time_scale = float(time_scale)

    def now(self) -> float:
        """Simulated seconds since the epoch (0 before it)."""
        return max(0.0, (time.time() - self.epoch) * self.time_scale)

    def __call__(self) -> float:
        return self.now()

    def wall_seconds(self, sim_seconds: float) -> float:
        return sim_seconds / self.time_scale
