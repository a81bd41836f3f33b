"""Chamfer distance in NumPy (evaluation, world frame) -- the torch twin used for training is in
:mod:`center.completion.pcn`.

Definition used everywhere in this package (PCN's "CD-L1" when ``squared=False``):

    CD(A, B) = 0.5 * ( mean_{a in A} min_{b in B} |a - b|  +  mean_{b in B} min_{a in A} |a - b| )

Why the symmetric mean of plain (not squared) distances: it is in metres, so a figure reads directly as
"typical surface error", and it punishes both missing regions (B -> A term) and hallucinated ones
(A -> B term). ``squared=True`` gives the squared variant (m^2) for comparison with other papers.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .base import as_cloud

__all__ = ["chamfer_distance", "nearest_distances"]


def nearest_distances(queries: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Euclidean distance from every query point to its nearest reference point (float64 (N,)).

    This is also the paper's incompleteness score when ``queries`` is the completed cloud and
    ``reference`` the partial scan."""
    q = as_cloud(queries)
    r = as_cloud(reference)
    d, _ = cKDTree(r).query(q, k=1)
    return np.asarray(d, dtype=np.float64)


def chamfer_distance(a: np.ndarray, b: np.ndarray, squared: bool = False) -> float:
    """Symmetric Chamfer distance (see module docstring); metres, or m^2 when ``squared``."""
    dab = nearest_distances(a, b)
    dba = nearest_distances(b, a)
    if squared:
        dab, dba = dab**2, dba**2
    return float(0.5 * (dab.mean() + dba.mean()))
