"""Object instances tracked across frames, as Voxblox++ does.

Every object voxel carries an instance label (majority of the frames' votes, :class:`VoxelVotes`). A new
frame's segment is associated with the instance that already owns the largest share of the segment's
voxels when that share reaches ``overlap_threshold`` (Voxblox++'s label propagation by overlap);
otherwise it starts a new instance. A segment with an ``instance_hint`` (ground-truth or Mask R-CNN
tracker ids) uses the hint as its global id directly.

Per voxel the map also accumulates the points' sum and normal sum, so an instance's cloud is the
voxel-downsampled centroids of the voxels it owns, with normals that point towards the cameras that saw
them. Normals come from the organised frame grid (cross product of the image-row and image-column
neighbour differences, i.e. the plane through the 4-neighbourhood): a k-d tree search per frame would
cost tens of milliseconds, this costs well under one.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import open3d as o3d

from center.mapping.segmentation import FrameView, Segmentation, Segmenter, frame_points_grid
from center.mapping.tsdf import MAX_LABEL, VoxelVotes, pack_voxel_keys

__all__ = ["ObjectMapParams", "ObjectInstance", "ObjectMap", "grid_normals"]


@dataclass(frozen=True)
class ObjectMapParams:
    """Settings of :class:`ObjectMap`.

    ``voxel_size`` 2 cm matches the TSDF; ``overlap_threshold`` 0.2 is low because a new view of an
    object mostly sees new surface, and only the part seen before can overlap. When that segment also covers at least ``merge_threshold`` of its
    voxels in other instances, those are merged into the oldest one (a view that bridges two fragments
    shows that they are one object; the merged-away ids stay resolvable via :meth:`ObjectMap.resolve`).
    Instances with fewer than
    ``min_voxels`` voxels or ``min_observations`` frames are not reported (noise and grazing fragments).
    ``stride`` subsamples frame pixels in :meth:`ObjectMap.integrate_frame`.
    """

    voxel_size: float = 0.02
    overlap_threshold: float = 0.2
    merge_threshold: float = 0.1
    min_voxels: int = 20
    min_observations: int = 1
    stride: int = 2
    max_normal_jump: float = 0.1

    def __post_init__(self) -> None:
        for name in ("voxel_size", "max_normal_jump"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"ObjectMapParams.{name} must be a positive number, got {v!r}")
        if not 0.0 < self.overlap_threshold <= 1.0:
            raise ValueError("ObjectMapParams.overlap_threshold must be in (0, 1]")
        if not 0.0 < self.merge_threshold <= self.overlap_threshold:
            raise ValueError("ObjectMapParams.merge_threshold must be in (0, overlap_threshold]")
        for name in ("min_voxels", "min_observations", "stride"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
                raise ValueError(f"ObjectMapParams.{name} must be a positive int, got {v!r}")


@dataclass(frozen=True)
class ObjectInstance:
    """A snapshot of one tracked object."""

    instance_id: int
    category: str
    observations: int
    last_seen: float
    n_points: int
    bbox_min: np.ndarray
    bbox_max: np.ndarray


@dataclass
class _Record:
    categories: Counter = field(default_factory=Counter)
    observations: int = 0
    last_seen: float = 0.0


def grid_normals(points: np.ndarray, camera_position: np.ndarray, max_jump: float = 0.1,
                 index: np.ndarray | None = None) -> np.ndarray:
    """Unit normals of an organised cloud (H, W, 3), oriented towards the camera; NaN where undefined.

    Central differences along rows and columns; a neighbour farther than ``max_jump`` (a depth edge) or
    missing makes the normal undefined rather than wrong. With ``index`` (flat pixel indices) only those
    pixels are computed and an (N, 3) array is returned, else (H, W, 3).
    """
    p = np.asarray(points, dtype=np.float64)
    h, w = p.shape[:2]
    flat = p.reshape(-1, 3)
    idx = np.arange(h * w) if index is None else np.asarray(index, dtype=np.int64)
    r, c = np.divmod(idx, w)
    inner = (r > 0) & (r < h - 1) & (c > 0) & (c < w - 1)
    ii = np.where(inner, idx, w + 1 if h > 2 and w > 2 else 0)
    du = flat[ii + 1] - flat[ii - 1] if w > 2 else np.full((len(idx), 3), np.nan)
    dv = flat[np.minimum(ii + w, h * w - 1)] - flat[np.maximum(ii - w, 0)]
    lim = (2.0 * max_jump) ** 2
    bad = ~inner | ~(np.einsum("ij,ij->i", du, du) <= lim) | ~(np.einsum("ij,ij->i", dv, dv) <= lim)
    n = np.cross(du, dv)
    norm = np.sqrt(np.einsum("ij,ij->i", n, n))
    bad |= ~(norm > 1e-12) | ~np.isfinite(flat[idx, 0])
    n = n / np.where(bad, 1.0, norm)[:, None]
    n[bad] = np.nan
    flip = np.einsum("ij,ij->i", n, np.asarray(camera_position, dtype=np.float64) - flat[idx]) < 0
    n[flip] = -n[flip]
    return n if index is not None else n.reshape(h, w, 3)


class ObjectMap:
    """Voxblox++-style instance map: global ids, categories, voxel clouds with normals."""

    def __init__(self, params: ObjectMapParams | None = None) -> None:
        self.params = params or ObjectMapParams()
        vs = self.params.voxel_size
        # per voxel: instance votes + summed (x, y, z, nx, ny, nz, point count)
        self._votes = VoxelVotes(vs, channels=7)
        self._records: dict[int, _Record] = {}
        self._next_id = 1
        self.frames = 0
        self.merges: dict[int, int] = {}
        """Merged-away instance id -> the id it was merged into."""

    @property
    def nbytes(self) -> int:
        """Bytes of the per-voxel votes and attributes (the object map's share of the center's memory)."""
        return self._votes.nbytes

    # ------------------------------------------------------------------ integration
    def integrate_frame(self, frame, segmenter: Segmenter, mask: np.ndarray | None = None) -> Segmentation:
        """Back-project a ``protocol.DepthFrame`` (with ``stride``), segment it and integrate it."""
        pts = frame_points_grid(frame, self.params.stride, mask)
        view = FrameView.from_frame(frame, self.params.stride)
        seg = segmenter.segment(pts, view)
        self.integrate(view, pts, seg)
        return seg

    def integrate(self, frame: FrameView, points_world: np.ndarray, segmentation: Segmentation) -> dict[int, int]:
        """Add one frame's segments; returns segment id -> global instance id."""
        pts = np.asarray(points_world, dtype=np.float64)
        labels = np.asarray(segmentation.labels)
        if pts.shape[:2] != labels.shape or pts.shape[-1] != 3:
            raise ValueError(f"points {pts.shape} and labels {labels.shape} do not match")
        self.frames += 1
        flat = pts.reshape(-1, 3)
        lab = labels.reshape(-1)
        finite = np.flatnonzero(np.all(np.isfinite(flat), axis=1))
        normals = grid_normals(pts, frame.camera_position, self.params.max_normal_jump, index=finite)
        # depth-edge pixels (no local plane) carry the least reliable labels: mask bleed across edges
        smooth = np.isfinite(normals[:, 0])
        finite, normals = finite[smooth], normals[smooth]
        obj = lab[finite] >= 0
        self._vote_background(flat[finite[~obj]])
        sel, normals = finite[obj], normals[obj]
        if len(sel) == 0:
            return {}
        keys, inside = pack_voxel_keys(flat[sel], self.params.voxel_size)
        sel, normals = sel[inside], normals[inside]
        seg = lab[sel].astype(np.int64)
        assign = self._associate(keys, seg, segmentation.instance_hint)
        gid = np.zeros(int(seg.max()) + 1, dtype=np.int64)
        gid[list(assign)] = list(assign.values())
        point_gid = gid[seg]
        values = np.concatenate([flat[sel], normals, np.ones((len(sel), 1))], axis=1)
        self._votes.add(flat[sel], point_gid, values)
        # per-instance bookkeeping (a loop over the frame's few segments, not over points)
        npix = np.bincount(seg, minlength=len(gid))
        for s, g in assign.items():
            rec = self._records.setdefault(g, _Record())
            rec.observations += 1
            rec.last_seen = float(frame.sim_time)
            rec.categories[segmentation.categories.get(s, "unknown")] += int(npix[s])
        return assign

    def resolve(self, g: int) -> int:
        """The id an instance id ended up under after merges (ids handed out earlier stay valid)."""
        g = int(g)
        while g in self.merges:
            g = self.merges[g]
        return g

    def _vote_background(self, points: np.ndarray) -> None:
        """Vote label 0 (not an object) into voxels the map already holds, so that voxels painted by a
        mask that bled over an edge are outvoted by the frames that see them as background. Voxels
        not yet in the map are not added: the map stays the size of the objects, not of the scene."""
        keys, inside = pack_voxel_keys(points, self.params.voxel_size)
        rows = self._votes.rows_of_keys(keys)
        known = rows >= 0
        if np.any(known):
            p = points[inside][known]
            self._votes.add(p, np.zeros(len(p), dtype=np.int64), np.zeros((len(p), 7)))

    def _merge(self, keep: int, gone: int) -> None:
        """Fold instance ``gone`` into ``keep`` (one segment overlapping both shows they are one)."""
        self._votes.relabel(gone, keep)
        old = self._records.pop(gone, None)
        if old is not None:
            rec = self._records.setdefault(keep, _Record())
            rec.observations += old.observations
            rec.last_seen = max(rec.last_seen, old.last_seen)
            rec.categories.update(old.categories)
        self.merges[gone] = keep

    def _associate(self, keys: np.ndarray, seg: np.ndarray, hint: dict[int, int] | None) -> dict[int, int]:
        """Global id per segment id present: the hint, else the best-overlapping instance, else new."""
        present = np.unique(seg)
        out: dict[int, int] = {}
        todo = []
        for s in present.tolist():
            if hint is not None and s in hint:
                g = int(hint[s])
                if not 1 <= g <= MAX_LABEL:
                    raise ValueError(f"instance hint {g} out of range 1..{MAX_LABEL}")
                out[s] = g
                self._next_id = max(self._next_id, g + 1)
            else:
                todo.append(s)
        if todo:
            # unique (segment, voxel) pairs, the instance that owns each voxel, overlap share per segment
            # (segment << 48 | voxel key) packs both in one int64 (keys use 48 bits)
            pair = np.unique((seg << 48) | keys)
            pseg, pkey = pair >> 48, pair & ((1 << 48) - 1)
            owner = self._votes.labels_of_keys(pkey)
            total = np.bincount(pseg, minlength=int(seg.max()) + 1)
            owned = owner >= 1
            hits: dict[int, list[int]] = {}
            if np.any(owned):
                so, cnt = np.unique((pseg[owned] << 16) | owner[owned], return_counts=True)
                for code, c in zip(so.tolist(), cnt.tolist(), strict=True):
                    s, g = code >> 16, code & 0xFFFF
                    if c >= self.params.merge_threshold * total[s]:
                        hits.setdefault(s, []).append((g, c))
            for s in todo:
                if s in hits and max(c for _, c in hits[s]) >= self.params.overlap_threshold * total[s]:
                    # the oldest overlapping instance keeps its id; others this segment bridges merge in
                    keep, *others = sorted(g for g, _ in hits[s])
                    for g in others:
                        if g in self._records or g in self._votes.labels():
                            self._merge(keep, g)
                    out[s] = keep
                else:
                    out[s] = self._next_id
                    self._next_id += 1
            # a merge may have renamed an id handed out above
            out = {s: self.resolve(g) for s, g in out.items()}
            if self._next_id > MAX_LABEL + 1:
                raise RuntimeError("too many object instances")
        return out

    # ------------------------------------------------------------------ queries
    def points(self, instance: int) -> np.ndarray:
        """Voxel-downsampled points (N, 3) of an instance (centroid of its points in each voxel)."""
        v = self._votes.values_at(self._votes.rows_of(instance))
        return v[:, :3] / v[:, 6:7]

    def normals(self, instance: int) -> np.ndarray:
        """Unit normals (N, 3) matching :meth:`points`, oriented towards the observing cameras."""
        n = self._votes.values_at(self._votes.rows_of(instance))[:, 3:6]
        norm = np.linalg.norm(n, axis=1, keepdims=True)
        out = np.zeros_like(n)
        ok = norm[:, 0] > 1e-12
        out[ok] = n[ok] / norm[ok]
        out[~ok] = (0.0, 0.0, 1.0)  # voxels seen only at depth edges: no local plane estimate
        return out

    def instance_ids(self) -> list[int]:
        """Ids of the reported instances (enough voxels and observations), ascending."""
        labs, cnt = np.unique(self._votes.label, return_counts=True)
        p = self.params
        return [int(g) for g, c in zip(labs.tolist(), cnt.tolist(), strict=True)
                if g >= 1 and c >= p.min_voxels and g in self._records
                and self._records[g].observations >= p.min_observations]

    def prune(self, is_structure: Callable[[np.ndarray], np.ndarray], max_share: float = 0.5) -> list[int]:
        """Drop instances whose share of points flagged by ``is_structure`` (N, 3) -> (N,) bool exceeds
        ``max_share``; returns the dropped ids.

        Why: a label-free segmenter learns the structure (walls) as it goes, so fragments of walls
        created by early frames are only recognisable later (see ``GeometricSegmenter.is_structure``).
        """
        dropped = []
        for g in self._votes.labels().tolist():
            if g < 1:
                continue
            pts = self.points(g)
            if len(pts) and float(np.mean(is_structure(pts))) > max_share:
                self._votes.remove_label(g)
                self._records.pop(g, None)
                dropped.append(int(g))
        return dropped

    def objects(self) -> list[ObjectInstance]:
        """Snapshots of the reported instances, by id."""
        out = []
        for g in self.instance_ids():
            rec = self._records[g]
            pts = self.points(g)
            out.append(ObjectInstance(
                instance_id=g, category=_majority(rec.categories), observations=rec.observations,
                last_seen=rec.last_seen, n_points=len(pts), bbox_min=pts.min(axis=0), bbox_max=pts.max(axis=0)))
        return out

    def clouds(self) -> dict[int, np.ndarray]:
        """Points of every reported instance (what :func:`center.evaluation.object_metrics` takes)."""
        return {g: self.points(g) for g in self.instance_ids()}

    def to_point_cloud(self, instance: int) -> o3d.geometry.PointCloud:
        """Legacy Open3D cloud with normals (for writing or for Open3D processing)."""
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(self.points(instance)))
        pcd.normals = o3d.utility.Vector3dVector(self.normals(instance))
        return pcd

    def save_ply(self, instance: int, path: str | Path) -> None:
        """Write an instance's cloud with normals as PLY."""
        if not o3d.io.write_point_cloud(str(path), self.to_point_cloud(instance)):
            raise OSError(f"could not write point cloud to {path}")


def _majority(votes: Counter) -> str:
    """Most voted category; ties broken alphabetically (deterministic); "unknown" loses to any other."""
    named = {k: v for k, v in votes.items() if k != "unknown"} or dict(votes)
    if not named:
        return "unknown"
    return min(named.items(), key=lambda kv: (-kv[1], kv[0]))[0]
