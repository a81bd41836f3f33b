"""Several completers' predictions as one cloud: missing surface wherever any of them predicts it.

Why: the learned completer's cloud is smooth and misses what its training shapes rarely hold (the inside of
a cabinet's open half, a plinth), the geometric one fills the bounding box's faces and mirrors about
symmetry planes but knows nothing of the category. Scoring against both gives the viewpoint search targets
either one sees; the cost is more tasks on surface only one of them believes in (the viewpoint history gives
up on those after a few useless views).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .base import Completer, as_cloud

__all__ = ["UnionCompleter"]


class UnionCompleter:
    """Concatenates the clouds of ``completers`` (each must implement ``Completer``); implements ``Completer``."""

    def __init__(self, completers: Sequence[Completer]) -> None:
        if not completers:
            raise ValueError("UnionCompleter needs at least one completer")
        self.completers = tuple(completers)

    def complete(self, points: np.ndarray) -> np.ndarray:
        """Partial world cloud (N, 3) -> every completer's predicted cloud, stacked (float64)."""
        cloud = as_cloud(points)
        return np.vstack([np.asarray(c.complete(cloud), dtype=np.float64).reshape(-1, 3) for c in self.completers])
