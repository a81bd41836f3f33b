"""Points against polylines: the nearest point of each segment, and the distance to a whole polyline.

Routes, contact spots and give-way checks all ask where a point lies along a route; one vectorised
projection answers them (points x segments).
"""

from __future__ import annotations

import numpy as np

__all__ = ["distance_to_polyline", "project_on_segments"]


def project_on_segments(points: np.ndarray, starts: np.ndarray, vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(t, dist), each (N, M): where each of ``points`` (N, 2) projects onto each segment ``starts[j] +
    t * vectors[j]`` (t clipped to [0, 1]) and how far it is from that nearest point."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    a = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
    v = np.asarray(vectors, dtype=np.float64).reshape(-1, 2)
    den = np.maximum((v**2).sum(axis=1), 1e-12)
    t = np.clip(((p[:, None, :] - a[None]) * v[None]).sum(axis=2) / den[None], 0.0, 1.0)
    near = a[None] + t[..., None] * v[None]
    return t, np.hypot(*(p[:, None, :] - near).transpose(2, 0, 1))


def distance_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance from each of ``points`` (N, 2) to the polyline (M, 2) (a single point when M is 1; inf
    for an empty one)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    line = np.asarray(polyline, dtype=np.float64).reshape(-1, 2)
    if len(line) == 0:
        return np.full(len(pts), np.inf)
    if len(line) == 1:
        return np.hypot(*(pts - line[0]).T)
    return project_on_segments(pts, line[:-1], np.diff(line, axis=0))[1].min(axis=1)
