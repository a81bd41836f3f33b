"""UnionCompleter: every completer's prediction in one cloud, so a gap either predicts becomes a target."""

from __future__ import annotations

import numpy as np
import pytest

from center.completion import Completer, GeometricCompleter, UnionCompleter
from center.core.objects import make_completer


class Shifted:
    """A stand-in completer: the input moved by a fixed offset."""

    def __init__(self, dx: float) -> None:
        self.dx = dx

    def complete(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, dtype=np.float32) + np.array([self.dx, 0.0, 0.0], dtype=np.float32)


def test_the_union_holds_each_completers_cloud() -> None:
    pts = np.random.default_rng(0).random((50, 3))
    out = UnionCompleter([Shifted(0.0), Shifted(5.0)]).complete(pts)
    assert isinstance(UnionCompleter([Shifted(0.0)]), Completer)
    assert out.shape == (100, 3) and out.dtype == np.float64
    np.testing.assert_allclose(out[:50], pts, atol=1e-6)
    np.testing.assert_allclose(out[50:, 0], pts[:, 0] + 5.0, atol=1e-6)


def test_a_half_seen_box_gets_the_geometric_completers_faces_too() -> None:
    """The front half of a box: the geometric completer fills the unseen back face, and the union keeps it."""
    rng = np.random.default_rng(1)
    front = np.column_stack([rng.random(3000) * 0.5, np.zeros(3000), rng.random(3000) * 0.8])  # y = 0 face
    side = np.column_stack([np.zeros(1500), rng.random(1500) * 0.4, rng.random(1500) * 0.8])  # x = 0 face
    partial = np.vstack([front, side])
    out = UnionCompleter([Shifted(0.0), GeometricCompleter()]).complete(partial)
    assert len(out) > len(partial)
    assert np.any(out[:, 1] > 0.35)  # points on the far faces, which the scan does not hold


def test_bad_input_and_configuration() -> None:
    with pytest.raises(ValueError, match="at least one"):
        UnionCompleter([])
    with pytest.raises(ValueError, match="non-finite"):
        UnionCompleter([Shifted(0.0)]).complete(np.array([[0.0, np.nan, 0.0]]))
    with pytest.raises(ValueError, match="learned, geometric or union"):
        make_completer("psychic")
    assert isinstance(make_completer("union"), UnionCompleter)
