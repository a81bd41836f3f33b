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
    if not _in_view(discs, height, margin, intrinsics, np.asarray(world_from_camera, dtype=np.float64), depth):
        # most frames see no other robot: back-projecting every pixel of each of them to find none took
        # 4.7 ms a frame, a tenth of the center's scan work (a cProfile of a medium lockstep mission)
        return np.zeros(depth.shape, dtype=bool)
    pts = backproject(depth, intrinsics, world_from_camera).reshape(-1, 3)
    hit = np.isfinite(pts[:, 2]) & (pts[:, 2] >= -margin) & (pts[:, 2] <= height + margin)
    inside = np.zeros(len(pts), dtype=bool)
    sel = np.flatnonzero(hit)
    if len(sel):
        d2 = ((pts[sel, None, 0] - discs[None, :, 0]) ** 2 + (pts[sel, None, 1] - discs[None, :, 1]) ** 2)
        inside[sel] = np.any(d2 <= (discs[None, :, 2] + margin) ** 2, axis=1)
    return inside.reshape(depth.shape)


def _in_view(discs: np.ndarray, height: float, margin: float, intrinsics: tuple[float, float, float, float],
             world_from_camera: np.ndarray, depth: np.ndarray) -> bool:
    """Whether any pixel of the frame can see into one of the (inflated) cylinders; False only when none can.

    Each cylinder's bounding box is put in the camera frame: a box wholly behind the camera, or nearer
    no part than the frame's farthest return, holds no pixel's point; a box wholly in front projects into
    the hull of its corners' projections, so a box whose corners all land beside the image (a pixel of
    slack for rounding) holds none either. A box that straddles the camera plane counts as in view."""
    fx, fy, cx, cy = (float(v) for v in intrinsics)
    h, w = depth.shape
    far = float(np.max(depth)) if depth.size else 0.0
    if not far > 0:
        return False
    r = discs[:, 2] + margin
    sx = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0])
    sy = np.array([-1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0])
    zs = np.array([-margin] * 4 + [height + margin] * 4)
    corners = np.stack([discs[:, None, 0] + sx * r[:, None], discs[:, None, 1] + sy * r[:, None],
                        np.broadcast_to(zs, (len(discs), 8))], axis=-1)  # (k, 8, 3)
    rot, t = world_from_camera[:3, :3], world_from_camera[:3, 3]
    cam = (corners - t) @ rot  # camera frame: x right, y down, z forward
    z = cam[..., 2]
    front = z.min(axis=1) > 1e-6
    if np.any(~front & (z.max(axis=1) > 0)):  # straddles the camera plane
        return True
    zz = np.where(front[:, None], z, 1.0)
    u = fx * cam[..., 0] / zz + cx
    v = fy * cam[..., 1] / zz + cy
    overlaps = (u.max(axis=1) >= -1) & (u.min(axis=1) <= w) & (v.max(axis=1) >= -1) & (v.min(axis=1) <= h)
    return bool(np.any(front & (z.min(axis=1) <= far) & overlaps))
