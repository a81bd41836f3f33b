"""Ground-truth figures for simulated missions: the explored share of the reachable free area.

The center knows no simulator; a run hands it the reachable free area as arrays (an ``.npz`` with
``mask`` [iy, ix], ``origin`` (x, y) and ``resolution``) and it compares its own map against them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass(frozen=True)
class GroundTruthArea:
    mask: np.ndarray  # bool [iy, ix]: floor a robot can reach and see
    origin: tuple[float, float]
    resolution: float
    objects: dict[int, np.ndarray] = field(default_factory=dict)
    """Surface samples (N, 3) per object instance, for O-Comp / O-RMS."""
    categories: dict[int, str] = field(default_factory=dict)

    @classmethod
    def load(cls, path: Path) -> GroundTruthArea:
        with np.load(path, allow_pickle=False) as data:
            objects: dict[int, np.ndarray] = {}
            categories: dict[int, str] = {}
            if "obj_ids" in data:
                ids, offsets, pts = data["obj_ids"], data["obj_offsets"], data["obj_points"]
                for k, oid in enumerate(ids):
                    objects[int(oid)] = pts[offsets[k] : offsets[k + 1]].astype(np.float64)
                categories = {int(i): str(c) for i, c in zip(ids, data["obj_categories"], strict=True)}
            return cls(data["mask"].astype(bool), (float(data["origin"][0]), float(data["origin"][1])),
                       float(data["resolution"]), objects, categories)

    def save(self, path: Path) -> None:
        ids = np.array(sorted(self.objects), dtype=np.int64)
        clouds = [np.asarray(self.objects[i], dtype=np.float32).reshape(-1, 3) for i in ids]
        offsets = np.concatenate([[0], np.cumsum([len(c) for c in clouds])]).astype(np.int64)
        points = np.vstack(clouds) if clouds else np.zeros((0, 3), np.float32)
        cats = np.array([self.categories.get(int(i), "unknown") for i in ids], dtype=str)
        np.savez_compressed(path, mask=self.mask, origin=np.asarray(self.origin), resolution=self.resolution,
                            obj_ids=ids, obj_offsets=offsets, obj_points=points, obj_categories=cats)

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
