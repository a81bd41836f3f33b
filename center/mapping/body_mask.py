"""Mask the pixels of a depth frame that see another robot's body.

Why: robots move, so a robot seen by another robot's camera is not part of the scene. If its pixels were
fused, the TSDF would gain phantom surfaces and the object map phantom instances (the geometric segmenter
would happily cluster a robot). Each other robot is modelled as a vertical cylinder (disc x, y, radius
from z = 0 to ``height``), which is conservative for a Fetch-like body.
"""

from __future__ import annotations

import numpy as np

from center.mapping.tsdf import backproject

__all__ = ["body_mask"]


def body_mask(depth_m: np.ndarray, intrinsics: tuple[float, float, float, float], world_from_camera: np.ndarray,
              discs: np.ndarray, height: float = 1.2, margin: float = 0.0) -> np.ndarray:
    """(H, W) bool: True where the back-projected pixel lies inside any robot cylinder.

    ``discs`` is (k, 3) rows ``x, y, radius`` in world metres; ``margin`` inflates every cylinder
    (radius and height) to absorb pose error and depth noise. Pixels without a return are never masked.
    """
    depth = np.asarray(depth_m, dtype=np.float64)
    discs = np.asarray(discs, dtype=np.float64).reshape(-1, 3)
    if depth.ndim != 2:
        raise ValueError(f"depth_m must be (H, W), got {depth.shape}")
    if not (np.isfinite(height) and height > 0) or not (np.isfinite(margin) and margin >= 0):
        raise ValueError("height must be positive and margin non-negative")
    if len(discs) == 0:
        return np.zeros(depth.shape, dtype=bool)
    if np.any(~np.isfinite(discs)) or np.any(discs[:, 2] < 0):
        raise ValueError("discs must be finite with non-negative radii")
    pts = backproject(depth, intrinsics, world_from_camera).reshape(-1, 3)
    hit = np.isfinite(pts[:, 2]) & (pts[:, 2] >= -margin) & (pts[:, 2] <= height + margin)
    inside = np.zeros(len(pts), dtype=bool)
    sel = np.flatnonzero(hit)
    if len(sel):
        d2 = ((pts[sel, None, 0] - discs[None, :, 0]) ** 2 + (pts[sel, None, 1] - discs[None, :, 1]) ** 2)
        inside[sel] = np.any(d2 <= (discs[None, :, 2] + margin) ** 2, axis=1)
    return inside.reshape(depth.shape)
