"""Ground-truth figures for simulated missions: the explored share of the reachable free area.

The center knows no simulator; a run hands it the reachable free area as arrays (an ``.npz`` with
``mask`` [iy, ix], ``origin`` (x, y) and ``resolution``) and it compares its own map against them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


@dataclass(frozen=True)
class GroundTruthArea:
    mask: np.ndarray  # bool [iy, ix]: floor a robot can reach and see
    origin: tuple[float, float]
    resolution: float

    @classmethod
    def load(cls, path: Path) -> GroundTruthArea:
        with np.load(path) as data:
            return cls(data["mask"].astype(bool), (float(data["origin"][0]), float(data["origin"][1])),
                       float(data["resolution"]))

    def save(self, path: Path) -> None:
        np.savez_compressed(path, mask=self.mask, origin=np.asarray(self.origin), resolution=self.resolution)

    def cell_centres(self) -> np.ndarray:
        iy, ix = np.nonzero(self.mask)
        return np.stack([self.origin[0] + (ix + 0.5) * self.resolution,
                         self.origin[1] + (iy + 0.5) * self.resolution], axis=1)

    def fraction(self, world_map: Any) -> float:
        """Share of ground-truth cells whose centre the map knows as free (or as anything known)."""
        pts = self.cell_centres()
        if len(pts) == 0:
            return 0.0
        known = world_map.known_at(pts)
        return float(known.mean())
