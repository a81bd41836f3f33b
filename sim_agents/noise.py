"""Structured-light depth noise after Handa et al. 2014 (ICL-NUIM).

Why: a perfect ray-cast depth map makes the reconstruction side look far better than it would be on a
real Primesense/RealSense; the dominant real errors are (a) disparity noise, which turns into depth noise
growing with z**2, (b) disparity quantisation, which makes depth come in discrete, z**2-spaced layers, and
(c) small lateral misregistration at depth edges. This module reproduces those three effects cheaply.

Model (all vectorised, per pixel):

1. Lateral jitter: each pixel looks its depth up at ``(u + du, v + dv)`` with ``du, dv ~ N(0, s_l**2)``
   (``s_l = lateral_std_px``, default 0.5 px) by bilinear interpolation. Where any of the four bilinear
   neighbours is invalid (0) the nearest neighbour is used instead, so jitter never invents depth by
   blending with "no return" (it *does* blend across depth edges, giving realistic mixed pixels).
2. Depth -> disparity: ``d = bf / z`` with a virtual baseline*focal ``bf`` (px*m) chosen so that the depth
   noise is ``depth_std_at_1m`` (default 1.5 mm) at 1 m: ``bf = sigma_d / sigma_z(1 m)`` (~111 px*m with
   ``sigma_d = 1/6`` px). Handa et al. use the Kinect constant 35130/z; we keep their sigma_d = 1/6 px and
   1/8 px quantisation but rescale the constant so the metric noise matches the well-known ~1.5 mm at 1 m.
3. Disparity noise: ``d' = d + N(0, sigma_d**2)``.
4. Quantisation: ``d'' = round(d' / q) * q`` with ``q = disparity_step_px`` (1/8 px sub-pixel steps).
5. Back to depth: ``z' = bf / d''``. To first order ``sigma_z = z**2 * sigma_d / bf``, i.e. proportional
   to z**2 (x9 from 1 m to 3 m). Since ``sigma_d > q`` the rounding is well dithered and adds only
   ``q**2/12`` to the disparity variance.

Invalid input pixels (0, NaN or inf) stay 0; results outside ``[min_range_m, max_range_m]`` become 0
(no return). A disabled spec is the exact identity (a copy), with no range clipping.
"""

from __future__ import annotations

import numpy as np

from sim_agents.params import NoiseSpec

__all__ = ["apply_depth_noise", "lateral_jitter", "disparity_noise"]


def _as_depth(depth_m: np.ndarray) -> np.ndarray:
    d = np.asarray(depth_m, dtype=np.float32)
    if d.ndim != 2:
        raise ValueError(f"depth_m must be a 2-D (H, W) array, got shape {d.shape}")
    return d


def lateral_jitter(depth_m: np.ndarray, std_px: float, rng: np.random.Generator) -> np.ndarray:
    """Resample ``depth_m`` at per-pixel Gaussian-shifted positions (bilinear, edge-clamped).

    Falls back to nearest-neighbour where a bilinear neighbour has no return (0), so holes do not spread
    fractional depths. ``std_px == 0`` returns a copy.
    """
    d = _as_depth(depth_m)
    if std_px <= 0.0:
        return d.copy()
    h, w = d.shape
    flat = d.ravel()
    uu = np.arange(w, dtype=np.float32)[None, :]
    vv = np.arange(h, dtype=np.float32)[:, None]
    su = np.clip(uu + np.float32(std_px) * rng.standard_normal((h, w), dtype=np.float32), 0.0, w - 1.0)
    sv = np.clip(vv + np.float32(std_px) * rng.standard_normal((h, w), dtype=np.float32), 0.0, h - 1.0)
    u0 = su.astype(np.intp)  # floor, since su >= 0
    v0 = sv.astype(np.intp)
    fu = su - u0
    fv = sv - v0
    du = (u0 < w - 1).astype(np.intp)  # +1 column unless on the last one (then its weight is 0)
    i00 = v0 * w + u0
    i10 = i00 + np.where(v0 < h - 1, w, 0)
    d00, d01, d10, d11 = flat[i00], flat[i00 + du], flat[i10], flat[i10 + du]
    # Bilinear is only trusted where every neighbour with non-zero weight has a return.
    w00, w01, w10, w11 = (1 - fu) * (1 - fv), fu * (1 - fv), (1 - fu) * fv, fu * fv
    ok = ((d00 > 0) | (w00 == 0)) & ((d01 > 0) | (w01 == 0)) & ((d10 > 0) | (w10 == 0)) & ((d11 > 0) | (w11 == 0))
    bil = d00 * w00 + d01 * w01 + d10 * w10 + d11 * w11
    nearest = flat[np.rint(sv).astype(np.intp) * w + np.rint(su).astype(np.intp)]
    return np.where(ok, bil, nearest).astype(np.float32)


def disparity_noise(depth_m: np.ndarray, spec: NoiseSpec, rng: np.random.Generator) -> np.ndarray:
    """Steps 2-5 of the model: depth -> noisy, quantised disparity -> depth. Invalid (<= 0) stays 0."""
    d = _as_depth(depth_m)
    valid = np.isfinite(d) & (d > 0.0)
    bf = spec.baseline_focal
    z = np.where(valid, d, 1.0).astype(np.float64)
    disp = bf / z
    if spec.disparity_std_px > 0.0:
        disp = disp + rng.normal(0.0, spec.disparity_std_px, size=disp.shape)
    if spec.disparity_step_px > 0.0:
        disp = np.rint(disp / spec.disparity_step_px) * spec.disparity_step_px
    good = valid & (disp > 0.0)
    out = np.where(good, bf / np.where(good, disp, 1.0), 0.0)
    return out.astype(np.float32)


def apply_depth_noise(
    depth_m: np.ndarray,
    spec: NoiseSpec,
    rng: np.random.Generator,
    min_range_m: float = 0.0,
    max_range_m: float = float("inf"),
) -> np.ndarray:
    """Return a noisy copy of ``depth_m`` (float32 metres, 0 = no return); see the module docstring.

    ``min_range_m``/``max_range_m`` are the sensor's valid range: noisy values outside it become 0.
    Deterministic for a given ``rng`` state; ``spec.enabled == False`` returns an exact copy.
    """
    d = _as_depth(depth_m)
    if not spec.enabled:
        return d.copy()
    clean = np.where(np.isfinite(d) & (d > 0.0), d, 0.0).astype(np.float32)
    jittered = lateral_jitter(clean, spec.lateral_std_px, rng)
    noisy = disparity_noise(jittered, spec, rng)
    in_range = (noisy >= min_range_m) & (noisy <= max_range_m)
    return np.where(in_range, noisy, 0.0).astype(np.float32)
