"""Object shape completion for reconstruction-task generation (paper section 4.2).

A completer turns an object's partial scan into a plausible complete cloud; the incompleteness score of
each completed point is its distance to the scan (:func:`nearest_distances`). Two implementations:
:class:`GeometricCompleter` (symmetry + bounding box, no weights) and :class:`LearnedCompleter`
(a small PCN shipped as ``weights/pcn_small.pt``); :class:`UnionCompleter` scores against several at
once. torch is imported only when the learned completer is first used, so symmetry-only callers stay light.
"""

from __future__ import annotations

from typing import Any

from .base import Completer, sample_points
from .geometric import GeometricCompleter, GeometricParams
from .metrics import chamfer_distance, nearest_distances
from .union import UnionCompleter

__all__ = [
    "Completer",
    "GeometricCompleter",
    "GeometricParams",
    "LearnedCompleter",
    "UnionCompleter",
    "CheckpointError",
    "DEFAULT_CHECKPOINT",
    "chamfer_distance",
    "nearest_distances",
    "sample_points",
]

_LAZY = {"LearnedCompleter", "CheckpointError", "DEFAULT_CHECKPOINT"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from . import learned

        return getattr(learned, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
