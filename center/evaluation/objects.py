"""Per-object completeness (O-Comp, eq. 7) and accuracy (O-RMS, eq. 8) of a reconstruction.

O-Comp(O, G) = share of ground-truth samples q in G with d(q, O) <= tau, in percent.
O-RMS(O, G) = mean over reconstructed points p in O of min_q |p - q| (the paper's "Object Accuracy";
despite the name, eq. 8 is a mean distance, not a root mean square, and we follow the equation).

Both use scipy cKDTrees. Objects never observed score O-Comp 0 and O-RMS None, so the O-Comp mean over
the scene punishes missed objects while the O-RMS mean is over observed objects only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["DEFAULT_TAU", "ObjectScore", "match_instances", "mean_scores", "object_metrics"]

#: Default completeness threshold (m). Why 5 cm: with 2 cm voxels a voxel centroid is off the surface by
#: up to ~1.7 cm (half the voxel diagonal), the head camera's depth noise is ~1.4 cm (1 sigma) at 3 m,
#: and ground-truth samples (2048 per object) lie a few cm apart, so a correct surface point can be ~2
#: cm from the nearest sample. 5 cm = 2.5 voxels covers those together yet is far below object sizes,
#: so a missing face is still counted as missing.
DEFAULT_TAU = 0.05


@dataclass(frozen=True)
class ObjectScore:
    """Score of one ground-truth object; ``fragments`` are the reconstructed instances matched to it."""

    instance: int
    o_comp: float
    o_rms: float | None
    points: int
    fragments: tuple[int, ...] = ()


def _cloud(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64).reshape(-1, 3)
    return a[np.all(np.isfinite(a), axis=1)]


def _score(instance: int, rec: np.ndarray, gt: np.ndarray, tau: float, fragments: tuple[int, ...]) -> ObjectScore:
    if len(rec) == 0 or len(gt) == 0:
        return ObjectScore(instance, 0.0, None, len(rec), fragments)
    d_gt, _ = cKDTree(rec).query(gt, k=1)
    d_rec, _ = cKDTree(gt).query(rec, k=1)
    return ObjectScore(instance, float(100.0 * np.mean(d_gt <= tau)), float(np.mean(d_rec)), len(rec), fragments)


def match_instances(reconstructed: dict[int, np.ndarray], ground_truth: dict[int, np.ndarray],
                    tau: float = DEFAULT_TAU, min_share: float = 0.5) -> dict[int, int | None]:
    """Pair reconstructed instances (e.g. from the geometric segmenter) with ground-truth objects.

    Each reconstructed point votes for the ground-truth object owning its nearest sample, if that is
    within ``tau``; the instance goes to the most voted object when at least ``min_share`` of its points
    voted for it, else to None (spurious). Several instances may go to one object (fragments).
    """
    _check_tau(tau)
    gt_ids = sorted(ground_truth)
    clouds = [_cloud(ground_truth[g]) for g in gt_ids]
    out: dict[int, int | None] = {int(r): None for r in reconstructed}
    if not gt_ids or sum(len(c) for c in clouds) == 0:
        return out
    owner = np.concatenate([np.full(len(c), i) for i, c in enumerate(clouds)])
    tree = cKDTree(np.vstack(clouds))
    for r in sorted(reconstructed):
        pts = _cloud(reconstructed[r])
        if len(pts) == 0:
            continue
        d, idx = tree.query(pts, k=1)
        near = owner[idx[d <= tau]]
        if len(near) == 0:
            continue
        votes = np.bincount(near, minlength=len(gt_ids))
        best = int(np.argmax(votes))
        if votes[best] >= min_share * len(pts):
            out[int(r)] = int(gt_ids[best])
    return out


def object_metrics(reconstructed: dict[int, np.ndarray], ground_truth: dict[int, np.ndarray],
                   tau: float = DEFAULT_TAU, matching: Literal["id", "overlap"] = "id",
                   min_share: float = 0.5) -> list[ObjectScore]:
    """O-Comp (%) and O-RMS (m) of every ground-truth object, sorted by id.

    ``matching="id"``: reconstructed instance ids are ground-truth ids (the ground-truth segmenter).
    ``matching="overlap"``: instances are paired by :func:`match_instances` and a ground-truth object is
    scored against the union of its fragments.
    """
    _check_tau(tau)
    if matching == "id":
        groups = {g: [g] if g in reconstructed else [] for g in ground_truth}
    elif matching == "overlap":
        pairs = match_instances(reconstructed, ground_truth, tau, min_share)
        groups = {g: sorted(r for r, m in pairs.items() if m == g) for g in ground_truth}
    else:
        raise ValueError(f"matching must be 'id' or 'overlap', got {matching!r}")
    scores = []
    for g in sorted(ground_truth):
        frags = groups[g]
        rec = np.vstack([_cloud(reconstructed[r]) for r in frags]) if frags else np.empty((0, 3))
        scores.append(_score(int(g), rec, _cloud(ground_truth[g]), tau, tuple(int(r) for r in frags)))
    return scores


def mean_scores(scores: list[ObjectScore]) -> tuple[float, float | None]:
    """(mean O-Comp over all objects, mean O-RMS over observed objects or None when none was)."""
    if not scores:
        return 0.0, None
    comp = float(np.mean([s.o_comp for s in scores]))
    rms = [s.o_rms for s in scores if s.o_rms is not None]
    return comp, (float(np.mean(rms)) if rms else None)


def _check_tau(tau: float) -> None:
    if isinstance(tau, bool) or not isinstance(tau, int | float) or not math.isfinite(tau) or tau <= 0:
        raise ValueError(f"tau must be a positive number, got {tau!r}")
