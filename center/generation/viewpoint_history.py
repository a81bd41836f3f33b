"""Per-object history of reconstruction viewpoints (paper 4.2, last paragraph).

"If an object has been scanned three times along neighboring viewpoints without
increasing the surface completeness, no more reconstruction tasks will be generated
inside the neighborhood of those viewpoints" -- holes that no reachable viewpoint can
see (a shelf's back against a wall, the floor under a sofa) would otherwise attract
tasks forever.

Rules (deterministic, order = recording order):

* A scan is *non-improving* when ``completeness_after - completeness_before <
  min_gain``.  Use an absolute completeness measure here (e.g.
  ``ObjectAssessment.completeness``), not the max-normalised mean score, which is
  relative and need not fall as the object fills in.
* Two viewpoints are *neighbours* when their camera positions are within
  ``radius_m`` and their optical axes within ``angle_deg``.
* For each non-improving record r, count the non-improving neighbours of r
  (including r) recorded after the latest *improving* neighbour of r (an improving
  scan nearby restarts the count).  When that count reaches ``strikes`` (3), those
  viewpoints are blocked: ``is_blocked`` rejects every candidate that is a neighbour of
  a blocked viewpoint.
* ``no_more_tasks`` gives up the whole object after ``give_up_after`` consecutive
  non-improving scans from anywhere (the latest records), since then every direction
  tried was hopeless.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["ViewpointHistory", "ViewpointRecord", "view_directions"]


def view_directions(viewpoints: np.ndarray) -> np.ndarray:
    """(M, 5) (x, y, z, theta, phi) -> (M, 3) unit optical axes (phi > 0 looks up)."""
    v = np.asarray(viewpoints, dtype=np.float64).reshape(-1, 5)
    th, ph = v[:, 3], v[:, 4]
    return np.stack([np.cos(ph) * np.cos(th), np.cos(ph) * np.sin(th), np.sin(ph)], axis=1)


@dataclass(frozen=True)
class ViewpointRecord:
    """One executed reconstruction scan of an object."""

    viewpoint: tuple[float, float, float, float, float]
    completeness_before: float
    completeness_after: float


@dataclass
class ViewpointHistory:
    """Record of all selected viewpoints per object and the completeness they achieved."""

    radius_m: float = 0.5
    angle_deg: float = 45.0
    strikes: int = 3
    min_gain: float = 0.01
    give_up_after: int = 6
    records: dict[int, list[ViewpointRecord]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.radius_m >= 0 or not 0 <= self.angle_deg <= 180:
            raise ValueError("radius_m must be >= 0 and angle_deg in [0, 180]")
        if self.strikes < 1 or self.give_up_after < 1:
            raise ValueError("strikes and give_up_after must be >= 1")

    # ------------------------------------------------------------------ record
    def record(
        self,
        instance: int,
        viewpoint: tuple[float, float, float, float, float] | np.ndarray,
        completeness_before: float,
        completeness_after: float,
    ) -> None:
        """Append one scan of ``instance`` taken at ``viewpoint`` (x, y, z, theta, phi)."""
        vp = np.asarray(viewpoint, dtype=np.float64).reshape(-1)
        if vp.shape != (5,) or not np.all(np.isfinite(vp)):
            raise ValueError(f"viewpoint must be 5 finite numbers, got {viewpoint!r}")
        if not (np.isfinite(completeness_before) and np.isfinite(completeness_after)):
            raise ValueError("completeness values must be finite")
        rec = ViewpointRecord(
            (float(vp[0]), float(vp[1]), float(vp[2]), float(vp[3]), float(vp[4])),
            float(completeness_before),
            float(completeness_after),
        )
        self.records.setdefault(int(instance), []).append(rec)

    # ------------------------------------------------------------------ queries
    def _neighbours(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(A, B) bool: viewpoint a_i is a neighbour of b_j (position and axis angle)."""
        dpos = np.linalg.norm(a[:, None, :3] - b[None, :, :3], axis=-1)
        cos = view_directions(a) @ view_directions(b).T
        return (dpos <= self.radius_m) & (cos >= np.cos(np.radians(self.angle_deg)) - 1e-12)

    def blocked(self, instance: int) -> np.ndarray:
        """(k, 5) viewpoints of ``instance`` whose neighbourhood is blocked (recording order)."""
        recs = self.records.get(int(instance), [])
        if not recs:
            return np.empty((0, 5))
        vps = np.array([r.viewpoint for r in recs], dtype=np.float64)
        gain = np.array([r.completeness_after - r.completeness_before for r in recs])
        bad = gain < self.min_gain
        nb = self._neighbours(vps, vps)
        idx = np.arange(len(recs))
        out = np.zeros(len(recs), dtype=bool)
        for i in np.nonzero(bad)[0]:  # a handful of scans per object
            good_nb = nb[i] & ~bad
            last_good = idx[good_nb].max() if good_nb.any() else -1
            streak = nb[i] & bad & (idx > last_good)
            if np.count_nonzero(streak) >= self.strikes:
                out |= streak
        return vps[out]

    def is_blocked(self, instance: int, candidates: np.ndarray) -> np.ndarray:
        """(M,) bool: candidate viewpoints (M, 5) inside a blocked neighbourhood."""
        c = np.asarray(candidates, dtype=np.float64).reshape(-1, 5)
        b = self.blocked(instance)
        if b.shape[0] == 0 or c.shape[0] == 0:
            return np.zeros(c.shape[0], dtype=bool)
        return self._neighbours(c, b).any(axis=1)

    def no_more_tasks(self, instance: int) -> bool:
        """True when the last ``give_up_after`` scans of the object all failed to improve it."""
        recs = self.records.get(int(instance), [])
        if len(recs) < self.give_up_after:
            return False
        tail = recs[-self.give_up_after :]
        return all(r.completeness_after - r.completeness_before < self.min_gain for r in tail)

    # ------------------------------------------------------------------ persistence
    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form (mission store / restart)."""
        return {
            "radius_m": self.radius_m,
            "angle_deg": self.angle_deg,
            "strikes": self.strikes,
            "min_gain": self.min_gain,
            "give_up_after": self.give_up_after,
            "records": {
                str(inst): [
                    {"viewpoint": list(r.viewpoint), "before": r.completeness_before, "after": r.completeness_after}
                    for r in recs
                ]
                for inst, recs in sorted(self.records.items())
            },
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ViewpointHistory:
        """Inverse of :meth:`to_dict` (validates every record)."""
        h = cls(
            radius_m=float(data.get("radius_m", 0.5)),
            angle_deg=float(data.get("angle_deg", 45.0)),
            strikes=int(data.get("strikes", 3)),
            min_gain=float(data.get("min_gain", 0.01)),
            give_up_after=int(data.get("give_up_after", 6)),
        )
        for inst, recs in dict(data.get("records", {})).items():
            for r in recs:
                h.record(int(inst), r["viewpoint"], float(r["before"]), float(r["after"]))
        return h
