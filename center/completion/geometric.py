"""Training-free completion: mirror the scan about the object's vertical principal planes, then fill
what symmetry cannot explain with samples on the faces of its upright oriented bounding box.

Why this shape prior: indoor furniture stands upright on the floor (z up) and is overwhelmingly
mirror-symmetric about vertical planes aligned with its footprint axes, while robots mostly see it from
one side. A partial scan therefore usually reveals the symmetry plane's *direction* (footprint PCA) but
not its *offset* (the centroid of a one-sided scan is biased toward the camera), so the plane goes through
the centre of the observed extent first, and a reflection is kept only when it agrees with the data
where reflected and observed points overlap.
The result is deliberately coarse -- the task generator only needs to know roughly where surface is
missing (paper section 4.2: "the prediction doesn't have to be very precise").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .base import as_cloud, sample_points

__all__ = ["GeometricParams", "GeometricCompleter", "Reflection", "footprint_frame", "find_reflection"]


@dataclass(frozen=True)
class GeometricParams:
    """Tuning of :class:`GeometricCompleter` (distances relative to the scan's bounding-box diagonal,
    so one setting serves lamps and beds alike)."""

    input_points: int = 2048  # the scan is resampled to this many points first (bounded run time)
    output_points: int = 3072  # exact size of the completed cloud
    match_tol: float = 0.04  # reflected point "agrees" within match_tol * diag of an observed point
    new_tol: float = 0.1  # a reflected point farther than new_tol * diag from the scan fills a gap
    min_overlap: float = 0.3  # fraction of reflected points that must land near the scan
    min_agreement: float = 0.7  # fraction of those overlapping points that must agree
    min_gain: float = 0.05  # a reflection must add at least this fraction of new points
    face_tol: float = 0.06  # a box-face sample is "explained" within face_tol * diag of the data
    face_coverage: float = 0.5  # faces explained below this fraction are filled
    face_samples: int = 1536  # samples spread over the box's five faces (bottom skipped: on the floor)
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("input_points", "output_points", "face_samples"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"GeometricParams.{name} must be a positive int, got {v!r}")
        if self.new_tol <= self.match_tol:
            raise ValueError("GeometricParams.new_tol must be > match_tol")
        for name in ("match_tol", "new_tol", "face_tol"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"GeometricParams.{name} must be > 0, got {v!r}")
        for name in ("min_overlap", "min_agreement", "min_gain", "face_coverage"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0.0 <= v <= 1.0):
                raise ValueError(f"GeometricParams.{name} must be in [0, 1], got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ValueError(f"GeometricParams.seed must be an int, got {self.seed!r}")


@dataclass(frozen=True)
class Reflection:
    """A kept mirror plane: normal ``axis`` (unit, horizontal) and offset along it, with its scores."""

    axis: np.ndarray  # (3,), horizontal unit normal of the vertical plane
    offset: float  # plane = {x : axis . x = offset}
    overlap: float
    agreement: float
    gain: float


def footprint_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid (3,) and rotation (3, 3) whose columns are the footprint's major axis, minor axis and z.

    PCA of the x-y footprint only: objects are upright, so yaw is the one free orientation parameter.
    """
    p = as_cloud(points)
    c = p.mean(axis=0)
    xy = p[:, :2] - c[:2]
    cov = xy.T @ xy / max(len(p), 1)
    w, v = np.linalg.eigh(cov)
    major = v[:, int(np.argmax(w))]
    rot = np.zeros((3, 3))
    rot[:2, 0] = major
    rot[:2, 1] = [-major[1], major[0]]
    rot[2, 2] = 1.0
    return c, rot


def find_reflection(
    points: np.ndarray, axis: np.ndarray, params: GeometricParams, tree: cKDTree | None = None
) -> Reflection | None:
    """Best vertical mirror plane with normal ``axis`` or None.

    Two candidate offsets: the centre of the observed extent along ``axis`` (right whenever the scan spans
    the object's depth, e.g. front face plus top, the usual robot view) and the centroid (right for
    evenly scanned objects). A finer offset search was tried and rejected: sliding a plane along a
    box-like object keeps its long faces in agreement, so the search could not tell offsets apart and
    hallucinated shifted copies (held-out Chamfer got worse than no completion). Each reflected point either lands near the scan
    (within ``new_tol``; there it must *agree*, i.e. lie within ``match_tol`` of an observed point) or in
    a gap (new surface). A candidate is *consistent* when enough reflected points land near the scan
    (``min_overlap``) and most of those agree (``min_agreement``). The first consistent
    candidate in that order wins (the centroid is only a fallback: on one-sided scans it is biased
    toward the camera and its plane cuts the object); it is kept only if it adds ``min_gain`` new points.
    """
    p = as_cloud(points)
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    tree = cKDTree(p) if tree is None else tree
    diag = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0))) or 1.0
    tol = params.match_tol * diag
    far = params.new_tol * diag
    u = p @ a
    lo, hi = float(u.min()), float(u.max())
    if hi - lo < 2 * tol:
        return None
    best: Reflection | None = None
    for s in (0.5 * (lo + hi), float(u.mean())):
        refl = p + np.outer(2.0 * (s - u), a)
        d, _ = tree.query(refl, k=1, distance_upper_bound=far)
        near = np.isfinite(d)  # lands where the scan has data nearby: it must agree there
        overlap = float(near.mean())
        gain = 1.0 - overlap  # lands in a gap: new surface
        if overlap < params.min_overlap:
            continue
        agreement = float((d[near] <= tol).mean())
        if agreement < params.min_agreement:
            continue
        best = Reflection(axis=a, offset=float(s), overlap=overlap, agreement=agreement, gain=gain)
        break
    # The best-supported plane adding nothing means the scan is already symmetric-complete along this
    # axis; a weaker plane must not be taken instead (it would hallucinate a shifted copy).
    return best if best is not None and best.gain >= params.min_gain else None


def _reflect(points: np.ndarray, r: Reflection) -> np.ndarray:
    u = points @ r.axis
    return points + np.outer(2.0 * (r.offset - u), r.axis)


def _box_face_samples(lo: np.ndarray, hi: np.ndarray, n: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Uniform samples (local frame) on the 4 side faces and the top of the box [lo, hi], area-weighted;
    one array per face."""
    ext = np.maximum(hi - lo, 1e-6)
    # faces: (fixed axis, fixed value, two free axes)
    faces = [(0, lo[0], 1, 2), (0, hi[0], 1, 2), (1, lo[1], 0, 2), (1, hi[1], 0, 2), (2, hi[2], 0, 1)]
    areas = np.array([ext[f[2]] * ext[f[3]] for f in faces])
    counts = np.maximum(8, np.round(n * areas / areas.sum()).astype(int))
    out = []
    for (k, val, i, j), m in zip(faces, counts, strict=True):
        pts = np.empty((int(m), 3))
        pts[:, k] = val
        pts[:, i] = lo[i] + rng.random(int(m)) * ext[i]
        pts[:, j] = lo[j] + rng.random(int(m)) * ext[j]
        out.append(pts)
    return out


class GeometricCompleter:
    """Symmetry + bounding-box completion (see module docstring); implements ``Completer``."""

    def __init__(self, params: GeometricParams | None = None) -> None:
        self.params = params or GeometricParams()
        self.last_reflections: list[Reflection] = []

    def complete(self, points: np.ndarray) -> np.ndarray:
        """Partial world-frame cloud (N, 3) -> completed cloud (``params.output_points``, 3)."""
        prm = self.params
        rng = np.random.default_rng(prm.seed)
        p = sample_points(as_cloud(points, min_points=4), prm.input_points, rng)
        c, rot = footprint_frame(p)
        cloud = p
        kept: list[Reflection] = []
        for k in (0, 1):
            r = find_reflection(cloud, rot[:, k], prm)
            if r is not None:
                cloud = np.concatenate([cloud, _reflect(cloud, r)], axis=0)
                kept.append(r)
        self.last_reflections = kept
        # Upright OBB of the (possibly mirrored) cloud in the footprint frame.
        local = (cloud - c) @ rot
        lo, hi = local.min(axis=0), local.max(axis=0)
        diag = float(np.linalg.norm(hi - lo)) or 1.0
        tree = cKDTree(local)
        fills = []
        for face in _box_face_samples(lo, hi, prm.face_samples, rng):
            d, _ = tree.query(face, k=1)
            far = d > prm.face_tol * diag
            if 1.0 - far.mean() < prm.face_coverage:
                fills.append(face[far])
        if fills:
            cloud = np.concatenate([cloud, np.concatenate(fills, axis=0) @ rot.T + c], axis=0)
        return sample_points(cloud, prm.output_points, rng)
