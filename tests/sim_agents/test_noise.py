"""Depth-noise model (Handa et al. 2014 style)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim_agents.noise import apply_depth_noise, disparity_noise, lateral_jitter
from sim_agents.params import NoiseSpec

SPEC = NoiseSpec()


def _wall(z: float, n: int = 300) -> np.ndarray:
    """A fronto-parallel wall: constant z-depth."""
    return np.full((n, n), z, dtype=np.float32)


def test_std_at_1m_and_quadratic_growth():
    rng = np.random.default_rng(0)
    s1 = float(np.std(apply_depth_noise(_wall(1.0), SPEC, rng)))
    s3 = float(np.std(apply_depth_noise(_wall(3.0), SPEC, rng)))
    assert s1 == pytest.approx(0.0015, rel=0.1)
    assert s3 / s1 == pytest.approx(9.0, rel=0.1)
    # unbiased to well below the noise level
    assert float(np.mean(apply_depth_noise(_wall(2.0), SPEC, rng))) == pytest.approx(2.0, abs=3e-4)


def test_quantisation_steps():
    out = apply_depth_noise(_wall(2.5, 100), SPEC, np.random.default_rng(1)).astype(np.float64)
    disp = SPEC.baseline_focal / out / SPEC.disparity_step_px
    np.testing.assert_allclose(disp, np.rint(disp), atol=1e-3)  # disparities on the 1/8 px grid
    levels = np.unique(out)
    assert 3 <= len(levels) < 60  # a few discrete depth layers, not a continuum
    # without noise, a depth between two layers snaps to one of them
    quiet = NoiseSpec(disparity_std_px=0.0, lateral_std_px=0.0)
    q = disparity_noise(np.array([[1.0, 1.0001]], np.float32), quiet, np.random.default_rng(0))
    assert q[0, 0] == q[0, 1]


def test_deterministic_and_seed_dependent():
    img = np.linspace(0.5, 4.0, 64 * 48, dtype=np.float32).reshape(48, 64)
    a = apply_depth_noise(img, SPEC, np.random.default_rng(42))
    b = apply_depth_noise(img, SPEC, np.random.default_rng(42))
    c = apply_depth_noise(img, SPEC, np.random.default_rng(43))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.dtype == np.float32 and a.shape == img.shape


def test_disabled_is_identity():
    img = np.random.default_rng(0).uniform(0, 6, (20, 30)).astype(np.float32)
    img[0, :5] = 0
    out = apply_depth_noise(img, NoiseSpec(enabled=False), np.random.default_rng(0), 0.35, 5.0)
    np.testing.assert_array_equal(out, img)
    assert out is not img


def test_invalid_stays_zero_and_range_clip():
    img = _wall(2.0, 50)
    img[10:20, 10:20] = 0.0
    img[30:40, 30:40] = np.nan
    out = apply_depth_noise(img, SPEC, np.random.default_rng(0))
    assert np.all(out[12:18, 12:18] == 0)  # interior of the hole (jitter may move its 1-px border)
    assert np.all(out[32:38, 32:38] == 0)
    assert np.all(out[45:, 45:] > 0)
    far = apply_depth_noise(_wall(4.999, 50), SPEC, np.random.default_rng(0), 0.35, 5.0)
    assert 0 < np.mean(far == 0) < 1  # the noisy tail beyond 5 m is cut
    assert far.max() <= 5.0
    assert np.all(apply_depth_noise(_wall(0.2, 20), SPEC, np.random.default_rng(0), 0.35, 5.0) == 0)


def test_lateral_jitter_shifts_by_subpixels():
    # A ramp along u: bilinear lookups at u + du give ramp values with std = slope * sigma.
    ramp = np.tile(np.linspace(1.0, 2.0, 101, dtype=np.float32), (200, 1))  # slope 0.01 per px
    j = lateral_jitter(ramp, 0.5, np.random.default_rng(0))
    resid = (j - ramp)[:, 5:-5]
    assert float(np.std(resid)) == pytest.approx(0.005, rel=0.1)
    assert abs(float(np.mean(resid))) < 2e-4
    # no depth is invented next to holes: every output is some input value or bilinear of valid ones
    holes = ramp.copy()
    holes[:, 50] = 0
    jh = lateral_jitter(holes, 0.5, np.random.default_rng(0))
    near_hole = jh[:, 49:52]
    assert np.all((near_hole == 0) | (near_hole > 1.4))
    np.testing.assert_array_equal(lateral_jitter(ramp, 0.0, np.random.default_rng(0)), ramp)


def test_noise_spec_validation():
    with pytest.raises(ValueError, match="disparity_std_px"):
        NoiseSpec(disparity_std_px=-1)
    with pytest.raises(ValueError, match="depth_std_at_1m"):
        NoiseSpec(depth_std_at_1m=0)
    with pytest.raises(ValueError, match="enabled"):
        NoiseSpec(enabled=1)  # type: ignore[arg-type]
    with pytest.raises(dataclasses.FrozenInstanceError):
        SPEC.enabled = False  # type: ignore[misc]
    with pytest.raises(ValueError):
        apply_depth_noise(np.zeros(5, np.float32), SPEC, np.random.default_rng(0))
