"""Points against polylines (center/planning/polylines.py)."""

from __future__ import annotations

import numpy as np

from center.planning import distance_to_polyline, project_on_segments


def test_distance_to_a_polyline_and_to_a_point() -> None:
    line = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]])
    pts = np.array([[2.0, 1.0], [5.0, 1.0], [-1.0, 0.0]])
    assert np.allclose(distance_to_polyline(pts, line), [1.0, 1.0, 1.0])
    assert np.allclose(distance_to_polyline(pts, line[:1]), [np.hypot(2, 1), np.hypot(5, 1), 1.0])
    assert np.isinf(distance_to_polyline(pts, np.zeros((0, 2)))).all()


def test_projection_onto_each_segment() -> None:
    t, dist = project_on_segments(np.array([[1.0, 1.0], [3.0, -2.0]]), np.array([[0.0, 0.0], [2.0, 0.0]]),
                                  np.array([[2.0, 0.0], [0.0, 0.0]]))  # the second segment has no length
    assert np.allclose(t, [[0.5, 0.0], [1.0, 0.0]])
    assert np.allclose(dist, [[1.0, np.hypot(1, 1)], [np.hypot(1, 2), np.hypot(1, 2)]])
