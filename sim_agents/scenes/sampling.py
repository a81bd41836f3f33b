"""Area-uniform surface sampling of triangle sets (ground-truth point clouds for coverage metrics)."""

from __future__ import annotations

import numpy as np

DEFAULT_SAMPLES_PER_OBJECT = 10_000


def triangle_areas(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Per-triangle area in m^2 (float64)."""
    tri = vertices[triangles].astype(np.float64)
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


def sample_surface(
    vertices: np.ndarray, triangles: np.ndarray, count: int, rng: np.random.Generator
) -> np.ndarray:
    """Draw `count` points uniformly by area on the given triangles; (count,3) float32.

    Uniform-by-area (not per triangle) so that completeness/accuracy metrics weight every
    square centimetre of an object equally regardless of how it was tessellated.
    """
    return sample_surface_faces(vertices, triangles, count, rng)[0].astype(np.float32)


def sample_surface_faces(
    vertices: np.ndarray, triangles: np.ndarray, count: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """``sample_surface`` in float64 plus the index of the triangle each point lies on (for its normal)."""
    if count <= 0 or len(triangles) == 0:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    areas = triangle_areas(vertices, triangles)
    total = areas.sum()
    if total <= 0.0:
        raise ValueError("cannot sample a surface with zero area")
    cdf = np.cumsum(areas) / total
    picks = np.searchsorted(cdf, rng.random(count) * cdf[-1], side="right")
    picks = np.minimum(picks, len(triangles) - 1)
    tri = vertices[triangles[picks]].astype(np.float64)
    r1 = np.sqrt(rng.random(count))
    r2 = rng.random(count)
    points = (1.0 - r1)[:, None] * tri[:, 0] + (r1 * (1.0 - r2))[:, None] * tri[:, 1] + (r1 * r2)[:, None] * tri[:, 2]
    return points, picks
