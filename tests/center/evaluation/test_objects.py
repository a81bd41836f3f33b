"""O-Comp / O-RMS (the paper's eqs. 7-8) on synthetic clouds with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from center.evaluation import DEFAULT_TAU, match_instances, mean_scores, object_metrics


def _plane(n: int = 40, spacing: float = 0.01, z: float = 0.0) -> np.ndarray:
    g = np.arange(n) * spacing
    x, y = np.meshgrid(g, g)
    return np.stack([x.ravel(), y.ravel(), np.full(x.size, z)], axis=1)


def test_identical_reconstruction_is_complete_and_exact() -> None:
    gt = {1: _plane()}
    (s,) = object_metrics({1: gt[1].copy()}, gt)
    assert s.o_comp == pytest.approx(100.0)
    assert s.o_rms == pytest.approx(0.0, abs=1e-12)
    assert s.points == len(gt[1]) and s.fragments == (1,)


def test_half_reconstruction_is_half_complete() -> None:
    gt = _plane(n=100)  # 1 m x 1 m
    half = gt[gt[:, 0] < 0.5 - 1e-9]
    (s,) = object_metrics({7: half}, {7: gt}, tau=0.005)
    assert s.o_comp == pytest.approx(50.0, abs=1.0)
    assert s.o_rms == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("d", [0.003, 0.02, 0.1])
def test_shift_gives_rms_equal_to_shift(d: float) -> None:
    gt = _plane(n=60, spacing=0.005)
    (s,) = object_metrics({1: gt + [0.0, 0.0, d]}, {1: gt})
    assert s.o_rms == pytest.approx(d, rel=1e-6)
    assert s.o_comp == pytest.approx(100.0 if d <= DEFAULT_TAU else 0.0)


def test_unobserved_objects_score_zero_and_none() -> None:
    gt = {1: _plane(), 2: _plane(z=1.0)}
    scores = object_metrics({1: gt[1]}, gt)
    assert [s.instance for s in scores] == [1, 2]
    assert scores[1].o_comp == 0.0 and scores[1].o_rms is None
    comp, rms = mean_scores(scores)
    assert comp == pytest.approx(50.0) and rms == pytest.approx(0.0)
    assert mean_scores([]) == (0.0, None)
    assert mean_scores(scores[1:]) == (0.0, None)


def test_overlap_matching_collects_fragments_and_flags_spurious() -> None:
    a, b = _plane(n=50), _plane(n=50) + [2.0, 0.0, 0.0]
    gt = {10: a, 20: b}
    left, right = a[a[:, 0] < 0.25], a[a[:, 0] >= 0.25]
    rec = {1: left, 2: right, 3: b[::2], 4: _plane(n=10) + [5.0, 5.0, 0.0]}
    pairs = match_instances(rec, gt)
    assert pairs == {1: 10, 2: 10, 3: 20, 4: None}
    scores = {s.instance: s for s in object_metrics(rec, gt, matching="overlap")}
    assert scores[10].fragments == (1, 2) and scores[10].o_comp == pytest.approx(100.0)
    assert scores[20].fragments == (3,) and scores[20].o_comp == pytest.approx(100.0)


def test_bad_arguments() -> None:
    with pytest.raises(ValueError):
        object_metrics({}, {1: _plane()}, tau=0.0)
    with pytest.raises(ValueError):
        object_metrics({}, {1: _plane()}, matching="nearest")  # type: ignore[arg-type]
