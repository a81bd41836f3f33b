"""Seconds to drive to a task, per mode: the one formula the assigners, the tail re-assignment and the
transit choice share.

Why one place: a reconstructor crawls at a third of an explorer's speed, but may drive a far route arm
tucked (``center/core/transit.py``): explorer speed for all but the last ``approach_m``, at the price of
the mode switches that costs. The MDMTSP's travel energy, the tail re-assignment's legs and the decision
to mark a route as a transit must weigh that the same way, or one of them prefers plans another rejects.
"""

from __future__ import annotations

import numpy as np


def leg_seconds(metres: np.ndarray | float, arriving_recon: np.ndarray | bool, task_recon: np.ndarray | bool,
                explorer_speed: float, reconstructor_speed: float, switch_s: float,
                approach_m: float | None) -> np.ndarray:
    """Seconds to drive ``metres`` to a task run as a reconstructor (``task_recon``) or an explorer, for a
    robot arriving as a reconstructor (``arriving_recon``) or not; arrays broadcast.

    The plain drive goes at the task's mode speed, with one switch when the robot arrives in the other
    mode. With ``approach_m`` set (and an explorer faster than a reconstructor), a reconstruction task may
    instead be reached arm tucked: explorer speed but for the last ``approach_m``, one switch when the robot
    arrives as an explorer, two (tuck, untuck) when it arrives as a reconstructor; the cheaper of the two."""
    d = np.asarray(metres, dtype=np.float64)
    recon = np.asarray(task_recon, dtype=bool)
    arriving = np.asarray(arriving_recon, dtype=bool)
    speed = np.where(recon, reconstructor_speed, explorer_speed)
    plain = d / speed + np.where(recon != arriving, switch_s, 0.0)
    if approach_m is None or explorer_speed <= reconstructor_speed:
        return plain
    fast = (np.maximum(d - approach_m, 0.0) / explorer_speed + np.minimum(d, approach_m) / reconstructor_speed
            + np.where(arriving, 2.0, 1.0) * switch_s)
    return np.where(recon, np.minimum(plain, fast), plain)
