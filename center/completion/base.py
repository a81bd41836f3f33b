"""The completion contract shared by the reconstruction-task generator and every completer.

Why a Protocol: the task generator (paper section 4.2) only needs "a partial object cloud in, a plausible
complete cloud out" to score incompleteness (distance of each completed point to the partial scan); it
must not care whether the answer comes from symmetry heuristics or a network, so completers are
interchangeable and testable in isolation. Everything is in the world frame (metres, z up, floor z = 0).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Completer", "as_cloud", "sample_points", "farthest_point_indices"]

DEFAULT_SAMPLES = 2048


@runtime_checkable
class Completer(Protocol):
    """Predicts the complete surface of one object from its partial scan (world frame in and out)."""

    def complete(self, points: np.ndarray) -> np.ndarray:
        """``points`` (N, 3) observed surface points -> (M, 3) float64 points of the predicted complete
        surface (M depends on the completer; typically 2048-4096)."""
        ...


def as_cloud(points: np.ndarray, *, min_points: int = 1) -> np.ndarray:
    """Validate and copy a point cloud to float64 (N, 3); rejects non-finite values early because a NaN
    would silently poison every nearest-neighbour distance downstream."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"expected an (N, 3) point cloud, got shape {p.shape}")
    if len(p) < min_points:
        raise ValueError(f"expected at least {min_points} points, got {len(p)}")
    if not np.isfinite(p).all():
        raise ValueError("point cloud contains non-finite values")
    return p


def farthest_point_indices(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``n`` (<= N) points chosen by farthest-point sampling from a random seed point.

    Why FPS: it spreads samples evenly over the observed surface, so dense close-range patches do not
    dominate the 2048 network inputs. Vectorised over the cloud (one O(N) update per pick).
    """
    p = as_cloud(points)
    if not 0 < n <= len(p):
        raise ValueError(f"n must be in [1, {len(p)}], got {n}")
    idx = np.empty(n, dtype=np.int64)
    idx[0] = int(rng.integers(len(p)))
    d2 = np.sum((p - p[idx[0]]) ** 2, axis=1)
    for i in range(1, n):
        idx[i] = int(np.argmax(d2))
        d2 = np.minimum(d2, np.sum((p - p[idx[i]]) ** 2, axis=1))
    return idx


def sample_points(
    points: np.ndarray,
    n: int = DEFAULT_SAMPLES,
    rng: np.random.Generator | None = None,
    method: str = "random",
) -> np.ndarray:
    """Resample a cloud to exactly ``n`` points (float64 (n, 3)), deterministic for a seeded ``rng``.

    * More points than ``n``: ``method="random"`` picks ``n`` distinct points uniformly (fast, keeps the
      density the sensor produced); ``method="fps"`` uses farthest-point sampling (even coverage, slower).
    * Fewer points than ``n``: every point is kept once and the rest are drawn with replacement, so no
      observed point is lost (the network's max-pool is insensitive to duplicates).

    ``rng`` defaults to ``np.random.default_rng(0)`` so the function is still reproducible when callers
    do not care about the stream (no global random state is touched).
    """
    p = as_cloud(points)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be a positive int, got {n!r}")
    if method not in ("random", "fps"):
        raise ValueError(f"method must be 'random' or 'fps', got {method!r}")
    rng = np.random.default_rng(0) if rng is None else rng
    if len(p) == n:
        return p.copy()
    if len(p) > n:
        if method == "fps":
            return p[farthest_point_indices(p, n, rng)]
        return p[np.sort(rng.choice(len(p), size=n, replace=False))]
    extra = rng.integers(len(p), size=n - len(p))
    return np.concatenate([p, p[extra]], axis=0)
