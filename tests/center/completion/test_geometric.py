"""GeometricCompleter: mirror symmetry recovers the hidden half of a box seen from one side."""

from __future__ import annotations

import numpy as np
import pytest

from center.completion import GeometricCompleter, GeometricParams, chamfer_distance, nearest_distances


def _box_surface(n: int, lo: np.ndarray, hi: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Area-uniform samples on the 5 visible faces of an axis box (no bottom)."""
    ext = hi - lo
    faces = [(0, 1, 2), (0, 1, 2), (1, 0, 2), (1, 0, 2), (2, 0, 1)]
    vals = [lo[0], hi[0], lo[1], hi[1], hi[2]]
    areas = np.array([ext[i] * ext[j] for _, i, j in faces])
    out = []
    for (k, i, j), v, m in zip(faces, vals, np.round(n * areas / areas.sum()).astype(int), strict=True):
        p = np.empty((m, 3))
        p[:, k] = v
        p[:, i] = lo[i] + rng.random(m) * ext[i]
        p[:, j] = lo[j] + rng.random(m) * ext[j]
        out.append(p)
    return np.concatenate(out)


def _yaw(points: np.ndarray, yaw: float, about: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return (points - about) @ r.T + about


@pytest.mark.parametrize("yaw", [0.0, 0.6])
def test_half_box_is_mirrored_onto_the_missing_half(yaw: float) -> None:
    """A cabinet seen from the front: front face, the whole top and the front halves of the sides.
    The back half (back face and rear side halves) is missing and must be recovered."""
    rng = np.random.default_rng(0)
    lo, hi = np.array([3.0, 1.0, 0.0]), np.array([5.0, 2.0, 1.0])  # 2 m wide, 1 m deep
    full = _box_surface(6000, lo, hi, rng)
    mid_y = 0.5 * (lo[1] + hi[1])
    seen = (full[:, 1] <= mid_y) | (full[:, 2] >= hi[2] - 1e-9)
    centre = 0.5 * (lo + hi)
    full, partial = _yaw(full, yaw, centre), _yaw(full[seen], yaw, centre)
    missing = full[~seen]

    comp = GeometricCompleter()
    out = comp.complete(partial)
    assert out.shape == (GeometricParams().output_points, 3)
    assert comp.last_reflections, "the front/back mirror plane should have been found"
    # The missing half is covered: almost every hidden surface point has a completed point nearby.
    d = nearest_distances(missing, out)
    assert np.quantile(d, 0.95) < 0.1
    assert nearest_distances(missing, partial).mean() > 3 * d.mean()
    assert chamfer_distance(out, full) < 0.5 * chamfer_distance(partial, full)


def test_complete_object_is_left_alone() -> None:
    """No hole, no hallucination: a fully observed box stays (close to) itself."""
    rng = np.random.default_rng(1)
    full = _box_surface(4000, np.zeros(3), np.array([1.0, 0.6, 0.8]), rng)
    out = GeometricCompleter().complete(full)
    assert chamfer_distance(out, full) < 0.03


def test_geometric_is_deterministic_and_validates() -> None:
    p = np.random.default_rng(2).random((500, 3))
    assert np.array_equal(GeometricCompleter().complete(p), GeometricCompleter().complete(p))
    with pytest.raises(ValueError):
        GeometricParams(min_agreement=1.5)
    with pytest.raises(ValueError):
        GeometricParams(new_tol=0.01)
    with pytest.raises(ValueError):
        GeometricCompleter().complete(np.zeros((2, 3)))
