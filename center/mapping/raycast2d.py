"""Vectorised 2D segment sampling shared by mapping, planning and task generation.

Every consumer (lidar carving, line-of-sight checks, route shortcutting) needs the
same primitive: "which grid cells does this batch of segments pass through".  We
sample each segment at a fixed metric step no larger than half a cell, which is
simple, fully vectorised and visits every cell a segment crosses except for
corner-grazing crossings of zero measure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SegmentSamples", "cell_to_xy", "sample_segments", "xy_to_cell"]


@dataclass(frozen=True, eq=False)
class SegmentSamples:
    """Flattened samples along a batch of segments.

    Attributes:
        x, y: world coordinates of each sample (metres).
        seg: index of the segment each sample belongs to.
        t: distance of the sample from the segment start (metres).
        remaining: distance from the sample to the segment end (metres).
    """

    x: np.ndarray
    y: np.ndarray
    seg: np.ndarray
    t: np.ndarray
    remaining: np.ndarray


def sample_segments(
    p0: np.ndarray,
    p1: np.ndarray,
    step: float,
    include_end: bool = False,
    max_samples: int = 20_000_000,
) -> SegmentSamples:
    """Sample segments ``p0[i] -> p1[i]`` every ``step`` metres.

    Samples are taken at ``t = 0, step, 2*step, ...`` strictly before the end point
    (or up to and including it when ``include_end``), so a caller can treat the end
    cell specially (a lidar hit must not be carved as free by its own beam).

    Args:
        p0: (n, 2) segment starts.
        p1: (n, 2) segment ends.
        step: sampling step in metres (use <= half the cell size).
        include_end: also emit a sample exactly at each end point.
        max_samples: guard against accidental huge allocations.
    """
    p0 = np.asarray(p0, dtype=np.float64).reshape(-1, 2)
    p1 = np.asarray(p1, dtype=np.float64).reshape(-1, 2)
    if p0.shape != p1.shape:
        raise ValueError(f"p0 and p1 must have the same shape, got {p0.shape} and {p1.shape}")
    if step <= 0:
        raise ValueError(f"step must be > 0, got {step}")
    d = p1 - p0
    length = np.hypot(d[:, 0], d[:, 1])
    n = p0.shape[0]
    if n == 0:
        e = np.empty(0)
        return SegmentSamples(e, e, np.empty(0, dtype=np.int64), e, e)
    k = int(np.ceil(length.max() / step)) + 1
    if n * k > max_samples:
        raise ValueError(f"segment sampling would create {n * k} samples (> {max_samples})")
    t = np.arange(k, dtype=np.float64) * step
    tt = np.broadcast_to(t, (n, k))
    mask = tt < length[:, None]
    seg2d = np.broadcast_to(np.arange(n)[:, None], (n, k))
    seg = seg2d[mask]
    ts = tt[mask]
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(length > 0, 1.0 / np.where(length > 0, length, 1.0), 0.0)
    dirx = d[:, 0] * u
    diry = d[:, 1] * u
    xs = p0[seg, 0] + dirx[seg] * ts
    ys = p0[seg, 1] + diry[seg] * ts
    rem = length[seg] - ts
    if include_end:
        idx = np.arange(n)
        xs = np.concatenate([xs, p1[:, 0]])
        ys = np.concatenate([ys, p1[:, 1]])
        seg = np.concatenate([seg, idx])
        ts = np.concatenate([ts, length])
        rem = np.concatenate([rem, np.zeros(n)])
    return SegmentSamples(xs, ys, seg.astype(np.int64, copy=False), ts, rem)


def xy_to_cell(
    x: np.ndarray, y: np.ndarray, origin_x: float, origin_y: float, resolution: float
) -> tuple[np.ndarray, np.ndarray]:
    """World (x, y) -> integer cell (iy, ix); cell (iy, ix) covers [o + i*res, o + (i+1)*res)."""
    ix = np.floor((np.asarray(x) - origin_x) / resolution).astype(np.int64)
    iy = np.floor((np.asarray(y) - origin_y) / resolution).astype(np.int64)
    return iy, ix


def cell_to_xy(
    iy: np.ndarray, ix: np.ndarray, origin_x: float, origin_y: float, resolution: float
) -> np.ndarray:
    """Integer cells (iy, ix) -> (..., 2) world xy of their centres (inverse of :func:`xy_to_cell`)."""
    x = origin_x + (np.asarray(ix, dtype=np.float64) + 0.5) * resolution
    y = origin_y + (np.asarray(iy, dtype=np.float64) + 0.5) * resolution
    return np.stack([x, y], axis=-1)
