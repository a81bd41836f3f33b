"""Head-camera poses aimed at a point of the two-room test scene, shared by the mapping tests."""

from __future__ import annotations

import math

import numpy as np

from sim_agents.params import BodySpec
from sim_agents.sensors import head_camera_pose


def head_pose_towards(x: float, y: float, target: tuple[float, float, float]) -> tuple[np.ndarray, float]:
    """``(world_from_camera, heading)`` of a robot at (x, y) whose head camera looks at ``target``."""
    body = BodySpec()
    dx, dy, dz = target[0] - x, target[1] - y, target[2] - body.head_camera_height
    theta = math.atan2(dy, dx)
    return head_camera_pose(x, y, theta, math.atan2(dz, math.hypot(dx, dy)), body), theta


def head_view(x: float, y: float, target: tuple[float, float, float]) -> np.ndarray:
    """The camera pose alone (see :func:`head_pose_towards`)."""
    return head_pose_towards(x, y, target)[0]
