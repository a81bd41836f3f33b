"""Per-frame object segmentation: which pixels belong to which (frame-local) object segment.

Two segmenters satisfy :class:`Segmenter`:

* :class:`GroundTruthSegmenter` reads the per-pixel instance ids a frame carries (the simulator's ids
  stand in for Mask R-CNN, as the paper uses Voxblox++ with Mask R-CNN); the id is passed on as an
  ``instance_hint`` so the object map keeps the simulator's ids.
* :class:`GeometricSegmenter` needs no labels (Voxblox++'s geometric half): drop the floor band, the
  ceiling layer and walls, then cluster the rest by Euclidean connectivity. Fragments of one object in
  one frame are merged across frames by voxel overlap in :class:`center.mapping.instances.ObjectMap`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from center.mapping.tsdf import backproject, pack_voxel_keys

__all__ = [
    "FrameView",
    "Segmentation",
    "Segmenter",
    "GroundTruthSegmenter",
    "GeometricParams",
    "GeometricSegmenter",
    "frame_points_grid",
]


@dataclass(frozen=True)
class FrameView:
    """What a segmenter may know about a frame besides its points, at the points' (strided) resolution."""

    camera_position: np.ndarray
    sensor: str = "head"
    instance: np.ndarray | None = None
    instance_categories: dict[int, str] | None = None
    seq: int = 0
    sim_time: float = 0.0
    robot_id: str = ""

    @classmethod
    def from_frame(cls, frame, stride: int = 1) -> FrameView:
        """View of a ``protocol.DepthFrame`` whose instance image is subsampled like its points."""
        inst = None if frame.instance is None else np.asarray(frame.instance)[::stride, ::stride]
        pose = np.asarray(frame.camera_pose, dtype=np.float64)
        return cls(camera_position=pose[:3, 3].copy(), sensor=frame.sensor, instance=inst,
                   instance_categories=dict(frame.instance_categories or {}), seq=int(frame.seq),
                   sim_time=float(frame.sim_time), robot_id=str(frame.robot_id))


def frame_points_grid(frame, stride: int = 1, mask: np.ndarray | None = None) -> np.ndarray:
    """World points (H', W', 3) of a ``protocol.DepthFrame`` (NaN: no return, out of range or masked)."""
    k = frame.intrinsics
    depth = frame.depth.astype(np.float64) * frame.depth_unit
    bad = (depth < max(frame.min_range, 1e-6)) | (depth > frame.max_range)
    if mask is not None:
        bad |= np.asarray(mask, dtype=bool)
    depth[bad] = 0.0
    return backproject(depth, (k.fx, k.fy, k.cx, k.cy), np.asarray(frame.camera_pose), stride)


@dataclass(frozen=True)
class Segmentation:
    """Per-pixel frame-local segment ids (-1 = not an object) with each segment's category.

    ``instance_hint`` maps a segment to a global instance id when the segmenter knows it (ground truth
    or a tracker); the object map then uses it instead of overlap association.
    """

    labels: np.ndarray
    categories: dict[int, str] = field(default_factory=dict)
    instance_hint: dict[int, int] | None = None

    @property
    def segment_ids(self) -> np.ndarray:
        """The distinct segment ids present (sorted, >= 0)."""
        u = np.unique(self.labels)
        return u[u >= 0]


class Segmenter(Protocol):
    """Anything that splits a frame's points into object segments."""

    def segment(self, frame_points: np.ndarray, frame: FrameView) -> Segmentation: ...


class GroundTruthSegmenter:
    """Segments = the frame's instance ids >= 1 (what a perfect Mask R-CNN would give)."""

    def segment(self, frame_points: np.ndarray, frame: FrameView) -> Segmentation:
        h, w = frame_points.shape[:2]
        if frame.instance is None:
            return Segmentation(np.full((h, w), -1, dtype=np.int32), {}, {})
        inst = np.asarray(frame.instance)
        if inst.shape != (h, w):
            raise ValueError(f"instance image {inst.shape} does not match the points {(h, w)}")
        ok = (inst >= 1) & np.isfinite(frame_points[..., 2])
        ids, inv = np.unique(inst[ok], return_inverse=True)
        labels = np.full((h, w), -1, dtype=np.int32)
        labels[ok] = inv.astype(np.int32)
        cats = frame.instance_categories or {}
        categories = {i: str(cats.get(int(g), "unknown")) for i, g in enumerate(ids)}
        return Segmentation(labels, categories, {i: int(g) for i, g in enumerate(ids)})


@dataclass(frozen=True)
class GeometricParams:
    """Settings of :class:`GeometricSegmenter` (metres).

    Walls are found by RANSAC of *vertical* planes (two points fix one) in NumPy with a seeded generator
    rather than open3d ``segment_plane``: it is deterministic and cheap (all hypotheses are scored in one
    array op). A plane is a wall when its inliers form a contiguous run at least ``wall_min_length``
    long and ``wall_min_height`` tall, or reach above ``wall_top_z`` (furniture rarely does). Walls are
    remembered (plane + extent along it) so later frames drop them too, also when seen too obliquely
    for RANSAC.
    """

    voxel_size: float = 0.04
    floor_band: float = 0.05
    ceiling_band: float = 0.08
    ceiling_min_z: float = 2.1
    tall_z: float = 2.05
    column_cell: float = 0.05
    max_depth: float = 4.0
    link_distance: float = 0.075
    min_cluster_voxels: int = 25
    ransac_hypotheses: int = 256
    ransac_threshold: float = 0.03
    max_planes: int = 4
    wall_band: float = 0.04
    wall_min_inliers: int = 60
    wall_min_length: float = 1.2
    wall_min_height: float = 0.7
    wall_top_z: float = 2.0
    run_gap: float = 0.2
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("voxel_size", "floor_band", "ceiling_band", "ceiling_min_z", "tall_z", "column_cell",
                     "max_depth", "link_distance",
                     "ransac_threshold", "wall_band", "wall_min_length", "wall_min_height", "wall_top_z",
                     "run_gap"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"GeometricParams.{name} must be a positive number, got {v!r}")
        for name in ("min_cluster_voxels", "ransac_hypotheses", "wall_min_inliers"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
                raise ValueError(f"GeometricParams.{name} must be a positive int, got {v!r}")
        if isinstance(self.max_planes, bool) or not isinstance(self.max_planes, int) or self.max_planes < 0:
            raise ValueError("GeometricParams.max_planes must be a non-negative int")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ValueError("GeometricParams.seed must be an int")


def _longest_run(s: np.ndarray, gap: float) -> tuple[float, float, np.ndarray]:
    """Longest contiguous run of 1D coordinates (no gap > ``gap``): (start, end, member mask)."""
    order = np.argsort(s)
    ss = s[order]
    breaks = np.flatnonzero(np.diff(ss) > gap)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [len(ss) - 1]])
    best = int(np.argmax(ss[ends] - ss[starts]))
    lo, hi = ss[starts[best]], ss[ends[best]]
    return float(lo), float(hi), (s >= lo) & (s <= hi)


def _cell_keys(cells: np.ndarray) -> np.ndarray:
    """Pack 2D integer cells into int64 (21 bits + offset per axis)."""
    c = cells + (1 << 20)
    return (c[:, 0] << 21) | c[:, 1]


class GeometricSegmenter:
    """Label-free segmentation: floor/ceiling/walls removed, the rest clustered (stateful: walls, ceiling)."""

    def __init__(self, params: GeometricParams | None = None) -> None:
        self.params = params or GeometricParams()
        self._rng = np.random.default_rng(self.params.seed)
        # Remembered walls, one row each: unit normal nx, ny (horizontal), offset d, extent s0, s1 along
        # the tangent (-ny, nx).
        self.walls = np.empty((0, 5))
        self.ceiling_z: float | None = None
        self._columns = np.empty(0, dtype=np.int64)  # sorted keys of tall-structure 2D cells

    # ------------------------------------------------------------------ structure
    def _update_structure(self, pts: np.ndarray) -> None:
        """Ceiling = the highest surface seen so far (a robust per-frame top); tall columns = 2D cells
        with a surface between ``tall_z`` (above furniture) and the ceiling band: walls, door jambs and
        lintels, window frames. Cells are dilated by one so that the wall's thickness band is covered."""
        p = self.params
        if len(pts) == 0:
            return
        top = float(np.quantile(pts[:, 2], 0.999))
        if top > p.ceiling_min_z:
            self.ceiling_z = top if self.ceiling_z is None else max(self.ceiling_z, top)
        if self.ceiling_z is None:
            return
        z = pts[:, 2]
        tall = pts[(z >= p.tall_z) & (z <= self.ceiling_z - p.ceiling_band)]
        if len(tall) == 0:
            return
        cells = np.unique(np.floor(tall[:, :2] / p.column_cell).astype(np.int64), axis=0)
        off = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)], dtype=np.int64)
        cells = (cells[:, None, :] + off[None, :, :]).reshape(-1, 2)
        self._columns = np.union1d(self._columns, _cell_keys(cells))

    def is_structure(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: floor band, ceiling band or a tall (wall) column, as learnt so far."""
        p = self.params
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out = pts[:, 2] <= p.floor_band
        if self.ceiling_z is not None:
            out |= pts[:, 2] >= self.ceiling_z - p.ceiling_band
        if len(self._columns):
            k = _cell_keys(np.floor(pts[:, :2] / p.column_cell).astype(np.int64))
            pos = np.minimum(np.searchsorted(self._columns, k), len(self._columns) - 1)
            out |= self._columns[pos] == k
        return out

    def _near_walls(self, xy: np.ndarray) -> np.ndarray:
        if len(self.walls) == 0:
            return np.zeros(len(xy), dtype=bool)
        n, d, s0, s1 = self.walls[:, :2], self.walls[:, 2], self.walls[:, 3], self.walls[:, 4]
        dist = np.abs(xy @ n.T - d)
        s = xy @ np.stack([-n[:, 1], n[:, 0]], axis=1).T
        m = self.params.wall_band
        return np.any((dist <= m) & (s >= s0[None, :] - m) & (s <= s1[None, :] + m), axis=1)

    def _remember_wall(self, n: np.ndarray, d: float, s0: float, s1: float) -> None:
        if n[0] < 0 or (n[0] == 0 and n[1] < 0):  # canonical sign so duplicates compare equal
            n, d, s0, s1 = -n, -d, -s1, -s0
        if len(self.walls):
            same = ((self.walls[:, :2] @ n) > math.cos(math.radians(5.0))) & \
                   (np.abs(self.walls[:, 2] - d) < self.params.wall_band) & \
                   (self.walls[:, 3] <= s1 + self.params.run_gap) & (self.walls[:, 4] >= s0 - self.params.run_gap)
            if np.any(same):
                i = int(np.flatnonzero(same)[0])
                self.walls[i, 3] = min(self.walls[i, 3], s0)
                self.walls[i, 4] = max(self.walls[i, 4], s1)
                return
        self.walls = np.vstack([self.walls, [n[0], n[1], d, s0, s1]])

    def _find_walls(self, pts: np.ndarray) -> np.ndarray:
        """RANSAC vertical planes on the (downsampled) points; returns the mask of wall points."""
        p = self.params
        wall = np.zeros(len(pts), dtype=bool)
        used = np.zeros(len(pts), dtype=bool)  # wall points and rejected planes' inliers
        for _ in range(p.max_planes):
            rest = np.flatnonzero(~used)
            if len(rest) < p.wall_min_inliers:
                break
            xy = pts[rest, :2]
            pairs = self._rng.integers(0, len(rest), size=(p.ransac_hypotheses, 2))
            t = xy[pairs[:, 1]] - xy[pairs[:, 0]]
            length = np.linalg.norm(t, axis=1)
            good = length > 0.3
            if not np.any(good):
                break
            t, pairs = t[good] / length[good, None], pairs[good]
            n = np.stack([t[:, 1], -t[:, 0]], axis=1)
            d = np.einsum("ij,ij->i", n, xy[pairs[:, 0]])
            score = (np.abs(xy @ n.T - d[None, :]) <= p.ransac_threshold).sum(axis=0)
            best = int(np.argmax(score))
            if score[best] < p.wall_min_inliers:
                break
            inl = np.abs(xy @ n[best] - d[best]) <= p.ransac_threshold
            # refine: total least squares line through the inliers
            c = xy[inl].mean(axis=0)
            _, _, vt = np.linalg.svd(xy[inl] - c, full_matrices=False)
            nn = vt[1] / np.linalg.norm(vt[1])
            dd = float(nn @ c)
            inl = np.abs(xy @ nn - dd) <= p.ransac_threshold
            tang = np.array([-nn[1], nn[0]])
            s = xy[inl] @ tang
            s0, s1, run = _longest_run(s, p.run_gap)
            z = pts[rest[inl][run], 2]
            tall = (z.max() - z.min()) >= p.wall_min_height
            is_wall = (run.sum() >= p.wall_min_inliers) and (
                ((s1 - s0) >= p.wall_min_length and tall) or (z.max() >= p.wall_top_z and tall))
            used[rest[inl]] = True  # not searched again in this frame either way
            if is_wall:
                self._remember_wall(nn, dd, s0, s1)
                wall[rest[inl][run]] = True
        return wall

    # ------------------------------------------------------------------ segmentation
    def segment(self, frame_points: np.ndarray, frame: FrameView) -> Segmentation:
        p = self.params
        h, w = frame_points.shape[:2]
        pts = frame_points.reshape(-1, 3)
        labels = np.full(h * w, -1, dtype=np.int32)
        ok = np.all(np.isfinite(pts), axis=1)
        cam = np.asarray(frame.camera_position, dtype=np.float64)
        self._update_structure(pts[ok])
        ok[ok] = np.linalg.norm(pts[ok] - cam, axis=1) <= p.max_depth
        idx = np.flatnonzero(ok)
        idx = idx[~self.is_structure(pts[idx])]
        if len(idx) == 0:
            return Segmentation(labels.reshape(h, w), {}, None)
        keys, inside = pack_voxel_keys(pts[idx], p.voxel_size)
        idx = idx[inside]
        vox, inv = np.unique(keys, return_inverse=True)
        cnt = np.bincount(inv, minlength=len(vox)).astype(np.float64)
        cen = np.stack([np.bincount(inv, weights=pts[idx, a], minlength=len(vox)) for a in range(3)], axis=1)
        cen /= cnt[:, None]
        wall = self._find_walls(cen) | self._near_walls(cen[:, :2])
        live = np.flatnonzero(~wall)
        if len(live) == 0:
            return Segmentation(labels.reshape(h, w), {}, None)
        pairs = cKDTree(cen[live]).query_pairs(p.link_distance, output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(live), len(live)))
        ncomp, comp = connected_components(graph, directed=False)
        size = np.bincount(comp, minlength=ncomp)
        # relabel: clusters big enough, largest first (ties by component id) -> 0..k-1
        order = np.lexsort((np.arange(ncomp), -size))
        big = order[size[order] >= p.min_cluster_voxels]
        remap = np.full(ncomp, -1, dtype=np.int32)
        remap[big] = np.arange(len(big), dtype=np.int32)
        vox_label = np.full(len(vox), -1, dtype=np.int32)
        vox_label[live] = remap[comp]
        labels[idx] = vox_label[inv]
        return Segmentation(labels.reshape(h, w), {i: "unknown" for i in range(len(big))}, None)
