"""sample_points and the NumPy / torch Chamfer distances against brute force."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from center.completion import Completer, GeometricCompleter, chamfer_distance, sample_points
from center.completion.base import farthest_point_indices
from center.completion.pcn import chamfer_l1


def _brute_cd(a: np.ndarray, b: np.ndarray, squared: bool = False) -> float:
    d = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))
    if squared:
        d = d**2
    return 0.5 * (d.min(axis=1).mean() + d.min(axis=0).mean())


def test_sample_points_is_deterministic_and_exact() -> None:
    p = np.random.default_rng(1).normal(size=(5000, 3))
    a = sample_points(p, 2048, np.random.default_rng(7))
    b = sample_points(p, 2048, np.random.default_rng(7))
    c = sample_points(p, 2048, np.random.default_rng(8))
    assert a.shape == (2048, 3) and np.array_equal(a, b) and not np.array_equal(a, c)
    f1 = sample_points(p, 256, np.random.default_rng(3), method="fps")
    f2 = sample_points(p, 256, np.random.default_rng(3), method="fps")
    assert np.array_equal(f1, f2) and len(np.unique(f1, axis=0)) == 256


def test_sample_points_upsamples_keeping_every_point() -> None:
    p = np.random.default_rng(2).normal(size=(100, 3))
    s = sample_points(p, 2048, np.random.default_rng(0))
    assert s.shape == (2048, 3)
    assert np.array_equal(s[:100], p)  # every observed point survives


def test_sample_points_rejects_bad_input() -> None:
    with pytest.raises(ValueError):
        sample_points(np.zeros((10, 2)), 5)
    with pytest.raises(ValueError):
        sample_points(np.full((10, 3), np.nan), 5)
    with pytest.raises(ValueError):
        sample_points(np.zeros((10, 3)), 0)
    with pytest.raises(ValueError):
        sample_points(np.zeros((10, 3)), 5, method="grid")


def test_fps_spreads_points() -> None:
    p = np.concatenate([np.zeros((500, 3)), np.eye(3)])  # a dense clump plus three outliers
    idx = farthest_point_indices(p, 4, np.random.default_rng(0))
    assert {500, 501, 502} <= set(idx.tolist())


@pytest.mark.parametrize("squared", [False, True])
def test_numpy_chamfer_matches_brute_force(squared: bool) -> None:
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(300, 3)), rng.normal(size=(200, 3)) + 0.3
    assert chamfer_distance(a, b, squared=squared) == pytest.approx(_brute_cd(a, b, squared), rel=1e-10)
    assert chamfer_distance(a, a) == pytest.approx(0.0, abs=1e-12)


def test_torch_chamfer_matches_brute_force_and_has_gradient() -> None:
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(2, 300, 3)), rng.normal(size=(2, 200, 3))
    ta = torch.tensor(a, dtype=torch.float64, requires_grad=True)
    cd = chamfer_l1(ta, torch.tensor(b, dtype=torch.float64))
    for i in range(2):
        assert float(cd[i].detach()) == pytest.approx(_brute_cd(a[i], b[i]), rel=1e-6)
    # Gradient equals autograd through the textbook cdist-min form.
    cd.sum().backward()
    ref_a = torch.tensor(a, dtype=torch.float64, requires_grad=True)
    d = torch.cdist(ref_a, torch.tensor(b, dtype=torch.float64))
    (0.5 * (d.min(2).values.mean(1) + d.min(1).values.mean(1))).sum().backward()
    assert torch.allclose(ta.grad, ref_a.grad, atol=1e-6)


def test_completers_satisfy_the_protocol() -> None:
    assert isinstance(GeometricCompleter(), Completer)
