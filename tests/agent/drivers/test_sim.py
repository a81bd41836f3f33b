"""What only the simulated body does: an arm asked to put its camera inside furniture measures nothing."""

from __future__ import annotations

import math

import numpy as np

from agent.drivers.sim import SimDriver
from sim_agents.params import SimParams
from sim_agents.scenes import Scene

from .conftest import SMALL_CAMERAS


def test_a_hand_camera_inside_the_table_top_measures_nothing_and_is_counted(two_rooms: Scene) -> None:
    """The two-room scene's table top spans x 1.4-2.6, y 2.1-2.9, z 0.71-0.75: a camera 2 cm under its
    top face is inside the solid; the same view from 0.5 m above the table sees the table."""
    d = SimDriver(two_rooms, (0.8, 2.5, 0.0), SimParams.from_dict(SMALL_CAMERAS), seed=3)
    inside = d.scan_hand((1.6, 2.5, 0.73, 0.0, -math.pi / 4))
    assert not np.any(inside.depth_mm) and np.all(inside.instance == -1)
    assert d.camera_in_solid_frames == 1
    above = d.scan_hand((1.6, 2.5, 1.25, 0.0, -math.pi / 4))
    assert np.mean(above.instance == 1) > 0.2
    assert d.camera_in_solid_frames == 1
