"""Ground truth the center is scored against: the floor area a robot can reach and see."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from center.core.evaluation import GroundTruthArea

from .scenes import Scene


def reachable_free_area(scene: Scene, resolution: float = 0.05, robot_radius: float = 0.3,
                        robot_height: float = 1.1) -> GroundTruthArea:
    """Free cells within a robot radius of a reachable robot-centre cell.

    The reachable set of the ground-truth grid holds robot *centres*; the floor the robot can explore
    extends one radius around them (up to walls and furniture), so the centres are dilated by the
    radius and clipped to the free cells.
    """
    gt = scene.ground_truth(resolution=resolution, robot_height=robot_height, robot_radius=robot_radius)
    r = int(np.ceil(robot_radius / resolution))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    disc = xx**2 + yy**2 <= r * r
    mask = ndimage.binary_dilation(gt.reachable, structure=disc) & gt.free
    objects = {int(i): np.asarray(p, dtype=np.float64) for i, p in scene.gt_samples.items()}
    categories = {int(o.instance_id): o.category for o in scene.objects}
    return GroundTruthArea(mask, (float(gt.origin[0]), float(gt.origin[1])), float(resolution), objects, categories)
