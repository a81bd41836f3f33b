"""Reconstruction task generation (paper section 4.2).

Per object (steps mirror the paper):

1. Sample N = 2048 points P uniformly over the observed surface (voxel-density
   weighted, deterministic seed per instance) and let the completer predict the
   complete cloud C.
2. Incompleteness S_c(q) = min_p |q - p| for q in C (cKDTree), minus a small dead band
   of sampling noise (see :class:`ReconstructionParams` for why), normalised by its
   max.  The mean score decides completeness (< tau) and ranks incomplete objects,
   highest first.
3. Greedy viewpoint selection on the selected object: take the point q with the
   highest remaining score, its PCA normal n (k neighbours on C, oriented away from the
   centroid of C), candidate viewpoints on the base of the optic cone with apex q and
   axis n (rings at a few distances and polar angles, rotated about n), each looking
   at q.  Keep reachable candidates: camera height within the arm's range, a base cell
   of the planning grid within arm reach (traversable, away from the predicted object
   footprint, not in front of the camera, arm segment not through a wall), camera not
   inside the object (off C by a clearance, not behind the observed surface) and over
   seen-free floor or over the object itself (not in a wall or another object), line of
   sight to q not through an occupied cell.  Coverage =
   sum of the current scores of the C points inside the candidate's frustum
   (reconstructor range and FOV), front-facing and not self-occluded (coarse z-buffer).
   Take the best, with its neighbours rotated about q's vertical axis (the task's overlapping
   frames, ``views_per_task``) that pass the same tests from its base, zero the scores it covers
   (the neighbours' too with ``neighbour_coverage``), repeat until ``max_tasks_per_object``,
   the best coverage is too small, or no apex yields a reachable candidate.
4. Candidates near viewpoints the :class:`ViewpointHistory` blocked are skipped, and
   objects it gave up on get no tasks.

A task carries both poses: the base pose (where the robot parks, facing its camera)
and the 5-DOF camera viewpoint the arm must hold (see :class:`ReconstructionTask`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from center.generation.reconstruction_params import ReconstructionParams
from center.generation.viewpoint_history import ViewpointHistory
from center.mapping.occupancy import FREE, OCCUPIED, OccupancyGrid
from center.mapping.raycast2d import sample_segments
from center.planning.grid_paths import PlanningGrid

__all__ = [
    "CompleterLike",
    "ObjectAssessment",
    "ObjectObservation",
    "ObjectScores",
    "ReconstructionResult",
    "ReconstructionTask",
    "VIEW_REJECTIONS",
    "ViewSearch",
    "behind_observed_surface",
    "camera_frames",
    "completion_normals",
    "cone_candidates",
    "coverage_floor",
    "estimate_normals",
    "generate_reconstruction_tasks",
    "incompleteness_scores",
    "look_at",
    "neighbour_angles",
    "orient_normals_by_scan",
    "rotated_about",
    "sample_uniform_surface",
    "score_object",
    "view_coverage",
    "visible_points",
]

_TWO_PI = 2.0 * np.pi
_BASE_TOP_K = 4


class CompleterLike(Protocol):
    """Anything that predicts a complete cloud from a partial one (GR-Net stand-ins)."""

    def complete(self, points: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True, eq=False)
class ObjectObservation:
    """One tracked object instance: its observed (partial) cloud in world metres, z up."""

    instance: int
    category: str
    points: np.ndarray
    normals: np.ndarray | None = None  # camera-facing, per point: the inside test; C's normals come from PCA
    taken: np.ndarray | None = None
    """(k, 5) viewpoints (x, y, z, theta, phi) of this object's tasks still on their way: what they are
    expected to see counts as seen, and they count toward ``max_tasks_per_object`` (the next views of an
    object can be chosen before its last ones are done, for robots that would otherwise wait)."""


@dataclass(frozen=True)
class ReconstructionTask:
    """A reconstructor-mode scan of one object.

    ``base_x, base_y, base_theta``: where the robot base must stand (a traversable
    planning cell) and its yaw, facing the camera position.  ``viewpoint`` = (x, y, z,
    theta, phi): the camera position the arm must hold and its optical axis (theta yaw
    in [0, 2 pi), phi elevation in [-pi/2, pi/2], positive up; the camera looks from the
    viewpoint toward ``target``, roll 0).  ``target``: the apex point q it aims at.
    ``coverage``: sum of normalised incompleteness scores it is expected to observe;
    ``score_points``: how many points of the predicted cloud that is (the neighbour views' included
    when ``neighbour_coverage``).
    """

    instance: int
    base_x: float
    base_y: float
    base_theta: float
    viewpoint: tuple[float, float, float, float, float]
    target: tuple[float, float, float]
    coverage: float
    score_points: int
    views: tuple[tuple[float, float, float, float, float], ...]
    """The hand-camera frames to take from the base, ``viewpoint`` first, then the neighbours that passed
    the viewpoint's tests (``_neighbour_views``)."""


VIEW_REJECTIONS: tuple[str, ...] = (
    "arm_height", "history", "too_close", "inside_object", "not_over_free_floor", "line_of_sight", "no_base_cell",
    "low_coverage",
)
"""Why a candidate viewpoint was not taken, in the order the tests run (a candidate counts at the first that
rejects it): camera outside the arm's height range; near a viewpoint the history blocked; closer than the
clearance to the predicted surface; behind the observed surface (inside the object); not over seen-free floor
or the object (a wall, another object, unknown floor); sight line to the target through an occupied cell; no
free base cell within arm reach; reachable, but the best of them would see too little (below the coverage
minimum: the search ends there)."""


@dataclass
class ViewSearch:
    """What the viewpoint search of one object tried: why an incomplete object got no (more) tasks.

    ``apexes``: target points tried; ``candidates``: cone viewpoints generated for them; ``rejected``:
    candidates per reason of :data:`VIEW_REJECTIONS`. Reported per object (``GET /objects``), so a user can
    tell an object that is out of the body's reach (most candidates outside the arm's height range) from one
    the map hides (walls, unknown floor) or one with nothing left worth a view.
    """

    apexes: int = 0
    candidates: int = 0
    rejected: dict[str, int] = field(default_factory=lambda: dict.fromkeys(VIEW_REJECTIONS, 0))

    def main_reason(self) -> tuple[str, float] | None:
        """The reason that rejected most candidates and its share of them (None when none was rejected)."""
        name = max(VIEW_REJECTIONS, key=lambda k: self.rejected.get(k, 0))
        count = self.rejected.get(name, 0)
        return (name, count / max(self.candidates, 1)) if count else None


@dataclass(frozen=True)
class ObjectAssessment:
    """Completeness verdict of one object this round.

    ``mean_score``: mean normalised incompleteness (the paper's S_c(C)); ``complete``:
    mean_score < tau.  ``completeness``: share of C within the dead band of the
    observation -- an absolute measure, use it for :class:`ViewpointHistory`.
    ``reason``: "complete", "incomplete", "given_up", "too_few_points",
    "completion_failed" or "not_selected" (beyond max_objects_per_round).
    """

    instance: int
    category: str
    mean_score: float
    complete: bool
    n_points: int
    n_tasks: int
    completeness: float
    reason: str
    view_search: ViewSearch | None = None
    """The viewpoint search of an object that was selected for tasks (None for the others)."""


@dataclass(frozen=True)
class ReconstructionResult:
    """Tasks (objects in rank order, greedy order within an object) and every object's verdict.

    ``objects``: scored objects by mean score (highest first, ties by instance), then
    the ones that could not be scored, in input order.
    """

    tasks: list[ReconstructionTask]
    objects: list[ObjectAssessment]


@dataclass(frozen=True, eq=False)
class ObjectScores:
    """Intermediate scoring of one object (exposed for tests and visualisation)."""

    sampled: np.ndarray  # P (N, 3)
    completed: np.ndarray  # C (M, 3)
    raw: np.ndarray  # S_c before the dead band (M,)
    scores: np.ndarray  # normalised, in [0, 1] (M,)
    dead_band: float
    mean_score: float
    completeness: float


# ---------------------------------------------------------------------- scoring
def sample_uniform_surface(points: np.ndarray, n: int, rng: np.random.Generator, voxel: float) -> np.ndarray:
    """(n, 3) points drawn uniformly *over the surface*: weights 1 / points-per-voxel.

    Raw clouds are denser where the sensor was close; plain random choice would make P
    (and hence the completion input) over-represent those parts.  With fewer than n
    points, all are kept and the rest drawn with replacement (the completer expects n).
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    keys = np.floor(pts / voxel).astype(np.int64)
    _, inv, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    w = 1.0 / counts[inv.reshape(-1)]
    w /= w.sum()
    m = pts.shape[0]
    if m >= n:
        idx = rng.choice(m, size=n, replace=False, p=w)
    else:
        idx = np.concatenate([np.arange(m), rng.choice(m, size=n - m, replace=True, p=w)])
    return pts[np.sort(idx)]


def incompleteness_scores(
    sampled: np.ndarray, completed: np.ndarray, params: ReconstructionParams
) -> tuple[np.ndarray, np.ndarray, float]:
    """(normalised scores, raw S_c, dead band) of each completed point (paper eq. 2).

    ``sampled``: the cloud S_c is measured to (P, or the whole scan with ``score_reference="scan"``);
    the dead band follows its median nearest-neighbour spacing.
    """
    tree = cKDTree(sampled)
    raw = tree.query(completed, k=1)[0]
    spacing = float(np.median(tree.query(sampled, k=2)[0][:, 1])) if sampled.shape[0] > 1 else 0.0
    dead = max(params.observed_tol_m, params.observed_tol_factor * spacing)
    s = np.maximum(raw - dead, 0.0)
    norm = max(float(s.max(initial=0.0)), params.score_norm_floor_m)
    return s / norm, raw, dead


def score_object(obs: ObjectObservation, completer: CompleterLike, params: ReconstructionParams) -> ObjectScores | str:
    """Sample, complete and score one object; a reason string when it cannot be scored."""
    pts = np.asarray(obs.points, dtype=np.float64).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if pts.shape[0] < params.min_object_points:
        return "too_few_points"
    rng = np.random.default_rng([params.seed, int(obs.instance) & 0xFFFFFFFF])
    p = sample_uniform_surface(pts, params.n_samples, rng, params.sample_voxel_m)
    c = np.asarray(completer.complete(p), dtype=np.float64)
    if c.ndim != 2 or c.shape[1] != 3:
        return "completion_failed"
    c = c[np.all(np.isfinite(c), axis=1) & (c[:, 2] >= params.min_point_height_m)]
    if c.shape[0] < params.normal_k:
        return "completion_failed"
    if c.shape[0] > params.max_completion_points:
        c = sample_uniform_surface(c, params.max_completion_points, rng, params.sample_voxel_m)
    scores, raw, dead = incompleteness_scores(p if params.score_reference == "samples" else pts, c, params)
    return ObjectScores(p, c, raw, scores, dead, float(scores.mean()), float(np.mean(raw <= dead)))


def estimate_normals(cloud: np.ndarray, k: int) -> np.ndarray:
    """(M, 3) unit PCA normals from k nearest neighbours, oriented away from the centroid."""
    k = min(k, cloud.shape[0])
    _, idx = cKDTree(cloud).query(cloud, k=k)
    nb = cloud[idx]  # (M, k, 3)
    d = nb - nb.mean(axis=1, keepdims=True)
    cov = np.einsum("mki,mkj->mij", d, d)
    _, vecs = np.linalg.eigh(cov)
    n = vecs[:, :, 0]
    out = np.sum(n * (cloud - cloud.mean(axis=0)), axis=1) < 0
    n[out] *= -1.0
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def orient_normals_by_scan(
    cloud: np.ndarray,
    normals: np.ndarray,
    observed: np.ndarray,
    scan: np.ndarray,
    scan_normals: np.ndarray,
) -> np.ndarray:
    """C's unit normals with their signs taken from the scan (``normal_orientation="scan"``).

    ``observed`` (M,) bool: the point lies within the dead band of the scan.  Its normal takes the side
    of its nearest scan point's camera-facing normal.  An unobserved point lies behind or beside the
    observed surface: when the offset q - p to its nearest scan point runs along its normal axis
    (|cos| > 0.5: the underside of a seen top, the back of a seen front) the normal points along the
    offset, away from the seen side; when it runs across (a seen face continued), it takes p's side.
    """
    n = np.array(normals, dtype=np.float64, copy=True)
    if scan.shape[0] == 0:
        return n
    _, idx = cKDTree(scan).query(cloud, k=1)
    pn = scan_normals[idx]
    off = cloud - scan[idx]
    dist = np.linalg.norm(off, axis=1)
    along = np.sum(n * off, axis=1)
    behind = ~observed & (np.abs(along) > 0.5 * np.maximum(dist, 1e-12))
    sign = np.where(behind, along, np.sum(n * pn, axis=1))
    n[sign < 0] *= -1.0
    return n


def completion_normals(obs: ObjectObservation, sc: ObjectScores, params: ReconstructionParams) -> np.ndarray:
    """(M, 3) unit normals of the completed cloud C, their signs from the scan's camera-facing normals when
    ``normal_orientation="scan"`` and the observation carries them (else away from C's centroid)."""
    cloud = sc.completed
    normals = estimate_normals(cloud, params.normal_k)
    if params.normal_orientation == "scan" and obs.normals is not None:
        pts = np.asarray(obs.points, dtype=np.float64).reshape(-1, 3)
        nrm = np.asarray(obs.normals, dtype=np.float64).reshape(-1, 3)
        if nrm.shape == pts.shape:
            ok = np.all(np.isfinite(pts), axis=1) & np.all(np.isfinite(nrm), axis=1)
            normals = orient_normals_by_scan(cloud, normals, sc.raw <= sc.dead_band, pts[ok], nrm[ok])
    return normals


def coverage_floor(sc: ObjectScores, params: ReconstructionParams) -> float:
    """The least coverage a view must offer to be worth making: ``min_coverage`` (absolute) or
    ``min_coverage_fraction`` of the object's total score, whichever is more."""
    return max(params.min_coverage, params.min_coverage_fraction * float(sc.scores.sum()))


def view_coverage(obs: ObjectObservation, sc: ObjectScores, views: Sequence[np.ndarray],
                  params: ReconstructionParams) -> np.ndarray:
    """(len(views),) what each view would still see of the predicted surface not yet observed: the sum of
    the normalised incompleteness scores of C's points visible from any of its frames ((k, 5) rows x, y,
    z, theta, phi each), as the viewpoint search weighs a candidate. Why: a view chosen some rounds ago may
    since have been seen through by other robots' scans; one below :func:`coverage_floor` is a view the
    search would not make now."""
    if not len(views):
        return np.zeros(0)
    normals = completion_normals(obs, sc, params)
    per_view = [np.asarray(v, dtype=np.float64).reshape(-1, 5) for v in views]
    if any(len(v) == 0 for v in per_view):
        raise ValueError("every view needs at least one frame")
    frames = np.concatenate(per_view)
    vis = visible_points(frames[:, :3], frames[:, 3], frames[:, 4], sc.completed, normals, params)
    starts = np.cumsum([0] + [len(v) for v in per_view[:-1]])
    return np.logical_or.reduceat(vis, starts, axis=0).astype(np.float64) @ sc.scores


# ---------------------------------------------------------------------- geometry
def look_at(cams: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(theta in [0, 2 pi), phi in [-pi/2, pi/2]) of cameras at ``cams`` looking at ``targets``.

    Straight up/down views (no horizontal component) get theta = 0.
    """
    d = np.asarray(targets, dtype=np.float64) - np.asarray(cams, dtype=np.float64)
    h = np.hypot(d[..., 0], d[..., 1])
    theta = np.where(h > 1e-12, np.mod(np.arctan2(d[..., 1], d[..., 0]), _TWO_PI), 0.0)
    theta = np.where(theta >= _TWO_PI, 0.0, theta)
    phi = np.arctan2(d[..., 2], h)
    return theta, phi


def camera_frames(theta: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward, right and up unit axes (K, 3) of roll-free cameras (image x = right)."""
    th = np.asarray(theta, dtype=np.float64)
    ph = np.asarray(phi, dtype=np.float64)
    f = np.stack([np.cos(ph) * np.cos(th), np.cos(ph) * np.sin(th), np.sin(ph)], axis=-1)
    r = np.stack([np.sin(th), -np.cos(th), np.zeros_like(th)], axis=-1)
    u = np.cross(r, f)
    return f, r, u


def cone_candidates(q: np.ndarray, n: np.ndarray, params: ReconstructionParams) -> np.ndarray:
    """(K, 3) camera positions on the base of the optic cone with apex q and axis n.

    One candidate on the axis plus ``n_cone_azimuths`` per polar ring, at every
    distance of ``cone_distances_m`` (all within the doubled apex range).
    """
    n = np.asarray(n, dtype=np.float64) / max(float(np.linalg.norm(n)), 1e-12)
    ref = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    a = np.cross(n, ref)
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    alpha = np.radians(params.cone_half_angle_deg)
    psi = np.arange(params.n_cone_azimuths) * (_TWO_PI / params.n_cone_azimuths)
    beta = np.repeat(np.asarray(params.cone_polar_fractions, dtype=np.float64) * alpha, psi.size)
    psi = np.tile(psi, len(params.cone_polar_fractions))
    dirs = (
        np.cos(beta)[:, None] * n
        + np.sin(beta)[:, None] * (np.cos(psi)[:, None] * a + np.sin(psi)[:, None] * b)
    )
    dirs = np.vstack([n[None, :], dirs])
    dist = np.asarray(params.cone_distances_m, dtype=np.float64)
    return (np.asarray(q, dtype=np.float64)[None, None, :] + dist[:, None, None] * dirs[None]).reshape(-1, 3)


def visible_points(
    cams: np.ndarray,
    theta: np.ndarray,
    phi: np.ndarray,
    cloud: np.ndarray,
    normals: np.ndarray,
    params: ReconstructionParams,
) -> np.ndarray:
    """(K, M) bool: cloud point m is seen by camera k.

    Inside the frustum (depth along the axis in the reconstructor range, within the
    horizontal and vertical half-FOV), front-facing (normal toward the camera) and the
    nearest surface along its pixel of a coarse z-buffer (self-occlusion).
    """
    f, r, u = camera_frames(theta, phi)
    # (K, M) projections as matrix products: p.a - cam.a (no (K, M, 3) temporary)
    k = cams.shape[0]
    axes = np.concatenate([f, r, u], axis=0)  # (3K, 3)
    proj = axes @ np.ascontiguousarray(cloud.T) - np.sum(axes * np.tile(cams, (3, 1)), axis=1)[:, None]
    z, x, y = proj[:k], proj[k : 2 * k], proj[2 * k :]
    th = np.tan(np.radians(params.hfov_deg) / 2.0)
    tv = np.tan(np.radians(params.vfov_deg) / 2.0)
    inside = (
        (z >= params.recon_min_range_m)
        & (z <= params.recon_max_range_m)
        & (np.abs(x) <= z * th)
        & (np.abs(y) <= z * tv)
    )
    # front-facing: n . (cam - p) > 0
    inside &= (cams @ np.ascontiguousarray(normals.T)) > np.sum(normals * cloud, axis=1)[None, :]
    w, h = params.zbuffer_px
    if w == 0 or h == 0:
        return inside
    kk, mm = np.nonzero(inside)
    if kk.size == 0:
        return inside
    zz = z[kk, mm]
    px = np.clip(((x[kk, mm] / (zz * th) + 1.0) * 0.5 * w).astype(np.int64), 0, w - 1)
    py = np.clip(((y[kk, mm] / (zz * tv) + 1.0) * 0.5 * h).astype(np.int64), 0, h - 1)
    key = (kk * h + py) * w + px
    zmin = np.full(k * w * h, np.inf)
    np.minimum.at(zmin, key, zz)
    seen = zz <= zmin[key] + params.zbuffer_depth_tol_m
    out = np.zeros(inside.shape, dtype=bool)
    out[kk[seen], mm[seen]] = True
    return out


def behind_observed_surface(cams: np.ndarray, scan: np.ndarray, scan_normals: np.ndarray, radius: float,
                            k: int = 8, scan_tree: cKDTree | None = None) -> np.ndarray:
    """(K,) bool: the camera lies behind the object's observed surface, i.e. inside the object.

    Why: the clearance from C only keeps cameras off the surface; the middle of a bed's mattress is 0.2 m
    from every face of it. The observed points carry normals that face the cameras that saw them, so a
    camera that most of its ``k`` nearest observed points (within ``radius``) face away from is on the
    inside of what was seen. Farther than ``radius`` from every observed point no camera is judged
    inside (a camera under a seen table top is free space, not a solid). ``scan_tree``: a k-d tree of
    ``scan`` built once for the many candidate sets of one object.
    """
    cams = np.asarray(cams, dtype=np.float64).reshape(-1, 3)
    out = np.zeros(len(cams), dtype=bool)
    if len(scan) == 0 or len(cams) == 0:
        return out
    k = min(k, len(scan))
    dist, idx = (scan_tree or cKDTree(scan)).query(cams, k=k, distance_upper_bound=radius)
    dist, idx = dist.reshape(len(cams), k), idx.reshape(len(cams), k)
    near = np.isfinite(dist)
    safe = np.where(near, idx, 0)
    facing = np.einsum("cki,cki->ck", cams[:, None, :] - scan[safe], scan_normals[safe])
    away = (near & (facing < 0.0)).sum(axis=1)
    return away > 0.5 * near.sum(axis=1)


# ---------------------------------------------------------------------- obstacles
@dataclass(frozen=True, eq=False)
class _Obstacles:
    """Occupied and seen-free cells (fine occupancy if given, else the planning grid's coarse state)."""

    occupied: np.ndarray
    free: np.ndarray
    origin_x: float
    origin_y: float
    resolution: float

    @classmethod
    def build(cls, planning: PlanningGrid, occupancy: OccupancyGrid | None) -> _Obstacles:
        if occupancy is None:
            st = planning.coarse_state
            return cls(st == OCCUPIED, st == FREE, planning.origin_x, planning.origin_y, planning.resolution)
        win = occupancy.touched_window()
        if win is None:
            win = (0, 1, 0, 1)
        st = occupancy.state(win)
        res = occupancy.resolution
        return cls(st == OCCUPIED, st == FREE, occupancy.origin_x + win[2] * res, occupancy.origin_y + win[0] * res, res)

    def _lookup(self, grid: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """``grid``'s flag per point; False outside the map."""
        ix = np.floor((x - self.origin_x) / self.resolution).astype(np.int64)
        iy = np.floor((y - self.origin_y) / self.resolution).astype(np.int64)
        h, w = grid.shape
        ok = (iy >= 0) & (iy < h) & (ix >= 0) & (ix < w)
        out = np.zeros(x.shape, dtype=bool)
        out[ok] = grid[iy[ok], ix[ok]]
        return out

    def at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Occupied flag per point; outside the map counts as free (nothing known there)."""
        return self._lookup(self.occupied, x, y)

    def free_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Seen-free flag per point; unknown cells (behind a wall's face: inside it) and outside the map
        are not free."""
        return self._lookup(self.free, x, y)

    def segments_blocked(self, p0: np.ndarray, p1: np.ndarray, ignore_box: np.ndarray) -> np.ndarray:
        """(S,) bool: segment crosses an occupied cell outside ``ignore_box`` (x0, y0, x1, y1)."""
        s = sample_segments(p0, p1, step=self.resolution / 2.0, include_end=True)
        ignored = (s.x >= ignore_box[0]) & (s.x <= ignore_box[2]) & (s.y >= ignore_box[1]) & (s.y <= ignore_box[3])
        hit = self.at(s.x, s.y) & ~ignored
        out = np.zeros(p0.shape[0], dtype=bool)
        out[s.seg[hit]] = True
        return out


def _observed_with_normals(obs: ObjectObservation) -> tuple[np.ndarray, np.ndarray]:
    """The observed points that have a finite normal, with it ((0, 3) each when there are none)."""
    if obs.normals is None:
        return np.zeros((0, 3)), np.zeros((0, 3))
    pts = np.asarray(obs.points, dtype=np.float64).reshape(-1, 3)
    nrm = np.asarray(obs.normals, dtype=np.float64).reshape(-1, 3)
    if nrm.shape != pts.shape:
        return np.zeros((0, 3)), np.zeros((0, 3))
    ok = np.all(np.isfinite(pts), axis=1) & np.all(np.isfinite(nrm), axis=1)
    return pts[ok], nrm[ok]


def _object_block_mask(planning: PlanningGrid, cloud: np.ndarray, params: ReconstructionParams) -> np.ndarray:
    """(H, W) bool: planning cells whose robot disc would overlap the predicted object."""
    h, w = planning.shape
    low = cloud[cloud[:, 2] <= params.robot_height_m]
    mask = np.zeros((h, w), dtype=bool)
    if low.shape[0] == 0:
        return mask
    iy, ix = planning.world_to_cell(low[:, :2])
    ok = (iy >= 0) & (iy < h) & (ix >= 0) & (ix < w)
    seeds = np.zeros((h, w), dtype=bool)
    seeds[iy[ok], ix[ok]] = True
    if not seeds.any():
        return mask
    pad = int(np.ceil(params.robot_radius_m / planning.resolution)) + 2
    y0, y1 = max(0, iy[ok].min() - pad), min(h, iy[ok].max() + pad + 1)
    x0, x1 = max(0, ix[ok].min() - pad), min(w, ix[ok].max() + pad + 1)
    dist = ndimage.distance_transform_edt(~seeds[y0:y1, x0:x1], sampling=planning.resolution)
    # a point may lie anywhere in its cell: add half a cell diagonal (conservative)
    mask[y0:y1, x0:x1] = dist < params.robot_radius_m + planning.resolution * 0.71
    return mask


def _select_bases(
    cams: np.ndarray,
    forward: np.ndarray,
    planning: PlanningGrid,
    allowed: np.ndarray,
    obstacles: _Obstacles,
    ignore_box: np.ndarray,
    params: ReconstructionParams,
) -> tuple[np.ndarray, np.ndarray]:
    """Best base cell per camera: (K, 2) xy and (K,) ok.  Vectorised over candidates x cells.

    A cell qualifies when it is allowed (traversable, clear of the object), its centre
    is within [arm_min_reach, arm_reach] of the camera xy, not in front of the camera
    and the arm segment to the camera crosses no occupied cell (outside the object's
    own footprint).  Score: clearance (capped) minus distance from mid reach.
    """
    k = cams.shape[0]
    res = planning.resolution
    rad = int(np.ceil(params.arm_reach_m / res)) + 1
    oy, ox = np.mgrid[-rad : rad + 1, -rad : rad + 1]
    oy, ox = oy.ravel(), ox.ravel()
    ciy, cix = planning.world_to_cell(cams[:, :2])
    iy = ciy[:, None] + oy[None, :]
    ix = cix[:, None] + ox[None, :]
    h, w = planning.shape
    inb = (iy >= 0) & (iy < h) & (ix >= 0) & (ix < w)
    iyc, ixc = np.clip(iy, 0, h - 1), np.clip(ix, 0, w - 1)
    centre = planning.cell_to_world(iyc, ixc)  # (K, O, 2)
    rel = centre - cams[:, None, :2]
    dist = np.hypot(rel[..., 0], rel[..., 1])
    ok = inb & allowed[iyc, ixc] & (dist <= params.arm_reach_m) & (dist >= params.arm_min_reach_m)
    if params.base_behind_camera:
        fxy = forward[:, :2]
        nrm = np.linalg.norm(fxy, axis=1)
        unit = fxy / np.maximum(nrm, 1e-12)[:, None]
        ahead = np.einsum("koj,kj->ko", rel, unit) > 0.0
        ok &= ~(ahead & (nrm > 0.1)[:, None])
    mid = 0.5 * (params.arm_min_reach_m + params.arm_reach_m)
    score = np.minimum(planning.clearance[iyc, ixc], params.base_clearance_cap_m) - 0.5 * np.abs(dist - mid)
    score = np.where(ok, score, -np.inf)
    top = min(_BASE_TOP_K, score.shape[1])
    order = np.argsort(-score, axis=1, kind="stable")[:, :top]  # (K, top)
    top_score = np.take_along_axis(score, order, axis=1)
    top_xy = np.take_along_axis(centre, order[..., None], axis=1)  # (K, top, 2)
    valid = np.isfinite(top_score)
    kk, tt = np.nonzero(valid)
    if kk.size:
        blocked = obstacles.segments_blocked(top_xy[kk, tt], cams[kk, :2], ignore_box)
        valid[kk[blocked], tt[blocked]] = False
    first = np.argmax(valid, axis=1)  # highest-scoring clear cell (order is by score)
    has = valid[np.arange(k), first]
    base = top_xy[np.arange(k), first]
    return base, has


def rotated_about(q: np.ndarray, cam: np.ndarray, theta: float, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cameras (A, 3) and yaws (A,) of ``cam`` turned by ``angles`` about the vertical axis through ``q``.

    The camera keeps its height and horizontal distance to q, so it keeps looking at q with the same
    elevation: the overlapping frames of one reconstruction view (the paper's "sufficient overlap
    between adjacent scanning frames").
    """
    c, s_ = np.cos(angles), np.sin(angles)
    vx, vy = cam[0] - q[0], cam[1] - q[1]
    cams = np.column_stack([q[0] + c * vx - s_ * vy, q[1] + s_ * vx + c * vy, np.full(len(angles), cam[2])])
    return cams, np.mod(theta + angles, _TWO_PI)


def neighbour_angles(count: int, spread: float) -> np.ndarray:
    """Turns of a view's neighbours about its target: +1, -1, +2, -2, ... times ``spread`` (``count`` - 1)."""
    return np.array([sgn * k * spread for k in range(1, count) for sgn in (1.0, -1.0)][: max(count - 1, 0)])


@dataclass(frozen=True, eq=False)
class _Surroundings:
    """What one object's camera tests look at: its predicted cloud, observed surface, the map's obstacles."""

    tree: cKDTree  # the completed cloud C
    footprint: cKDTree  # C's xy
    scan: np.ndarray
    scan_normals: np.ndarray
    scan_tree: cKDTree | None
    obstacles: _Obstacles
    box: np.ndarray  # the object's xy box with the line-of-sight margin: its own cells block no sight line
    params: ReconstructionParams

    def clear_of_surface(self, cams: np.ndarray) -> np.ndarray:
        return self.tree.query(cams, k=1)[0] >= self.params.camera_clearance_m

    def outside_object(self, cams: np.ndarray) -> np.ndarray:
        return ~behind_observed_surface(cams, self.scan, self.scan_normals, self.params.inside_test_radius_m,
                                        scan_tree=self.scan_tree)

    def over_free_floor(self, cams: np.ndarray) -> np.ndarray:
        """The arm holds the camera over seen-free floor, or over the object itself (a table top seen from
        above); a camera over an occupied or unknown cell elsewhere is inside a wall or another object (the
        2D map only knows a wall's face: its inside is unknown)."""
        res = self.obstacles.resolution
        over_object = self.footprint.query(cams[:, :2], distance_upper_bound=res)[0] <= res
        return self.obstacles.free_at(cams[:, 0], cams[:, 1]) | over_object

    def sight_clear(self, cams: np.ndarray, q: np.ndarray) -> np.ndarray:
        return ~self.obstacles.segments_blocked(cams[:, :2], np.broadcast_to(q[:2], (len(cams), 2)), self.box)

    def arm_holds(self, cams: np.ndarray, base: np.ndarray) -> np.ndarray:
        """The arm reaches each camera from ``base`` and its segment crosses no occupied cell.

        (Not ``base_behind_camera``: that rule picks the base for the viewpoint; a neighbour turned 12
        degrees about the target leaves the base a little to the side of where it was behind the camera,
        and the half-plane test dropped 11 of the two-room mission's 24 neighbours for a body that barely
        edges into the frame.)"""
        d = np.hypot(cams[:, 0] - base[0], cams[:, 1] - base[1])
        ok = (d >= self.params.arm_min_reach_m) & (d <= self.params.arm_reach_m)
        idx = np.nonzero(ok)[0]
        if idx.size:
            ok[idx] = ~self.obstacles.segments_blocked(np.broadcast_to(base, (idx.size, 2)), cams[idx, :2], self.box)
        return ok


def _neighbour_views(q: np.ndarray, cam: np.ndarray, theta: float, phi: float, base: np.ndarray,
                    around: _Surroundings) -> np.ndarray:
    """(k, 5) neighbours of the view (cam, theta, phi) of target q that pass the viewpoint's tests.

    Each neighbour is taken from the same base: the arm must reach it, and the camera must be clear of
    the predicted surface, outside the observed one, over free floor (not in a wall) and see q. A
    neighbour that fails is tried again at ``neighbour_retry_fraction`` of its turn (nearer the
    viewpoint, which passed), and left out when that fails too.
    """
    p = around.params
    angles = neighbour_angles(p.views_per_task, np.radians(p.view_spread_deg))
    if angles.size == 0:
        return np.zeros((0, 5))

    def passing(turns: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cams, thetas = rotated_about(q, cam, theta, turns)
        ok = (around.clear_of_surface(cams) & around.outside_object(cams) & around.over_free_floor(cams)
              & around.sight_clear(cams, q) & around.arm_holds(cams, base))
        return cams, thetas, ok

    cams, thetas, ok = passing(angles)
    if p.neighbour_retry_fraction > 0.0 and not ok.all():
        again = np.nonzero(~ok)[0]
        c2, t2, ok2 = passing(angles[again] * p.neighbour_retry_fraction)
        cams[again[ok2]], thetas[again[ok2]], ok[again[ok2]] = c2[ok2], t2[ok2], True
    return np.column_stack([cams, thetas, np.full(len(angles), phi)])[ok]


# ---------------------------------------------------------------------- selection
def _select_viewpoints(
    obs: ObjectObservation,
    sc: ObjectScores,
    planning: PlanningGrid,
    obstacles: _Obstacles,
    history: ViewpointHistory | None,
    params: ReconstructionParams,
) -> tuple[list[ReconstructionTask], ViewSearch]:
    """Greedy optic-cone viewpoint selection on one incomplete object (step 3), with what it rejected."""
    cloud = sc.completed
    normals = completion_normals(obs, sc, params)
    tree = cKDTree(cloud)
    scan, scan_normals = _observed_with_normals(obs)
    allowed = planning.traversable & ~_object_block_mask(planning, cloud, params)
    m = params.los_object_margin_m
    box = np.array([cloud[:, 0].min() - m, cloud[:, 1].min() - m, cloud[:, 0].max() + m, cloud[:, 1].max() + m])
    around = _Surroundings(tree, cKDTree(cloud[:, :2]), scan, scan_normals, cKDTree(scan) if len(scan) else None,
                           obstacles, box, params)
    scores = sc.scores.copy()
    limit = params.max_tasks_per_object
    if obs.taken is not None and len(obs.taken):
        taken = np.asarray(obs.taken, dtype=np.float64).reshape(-1, 5)
        scores[visible_points(taken[:, :3], taken[:, 3], taken[:, 4], cloud, normals, params).any(axis=0)] = 0.0
        limit -= len(taken)
    apex_ok = np.ones(cloud.shape[0], dtype=bool)
    min_cov = coverage_floor(sc, params)
    tasks: list[ReconstructionTask] = []
    search = ViewSearch()
    rejected = search.rejected

    def passing(keep: np.ndarray, ok: np.ndarray, reason: str) -> np.ndarray:
        rejected[reason] += int(np.count_nonzero(keep & ~ok))
        return keep & ok

    while len(tasks) < limit:
        chosen = None
        for _ in range(params.max_apex_tries):
            masked = np.where(apex_ok, scores, -1.0)
            qi = int(np.argmax(masked))
            if masked[qi] <= 0.0:
                break
            q = cloud[qi]
            apex_ok[tree.query_ball_point(q, params.apex_exclusion_radius_m)] = False
            cams = cone_candidates(q, normals[qi], params)
            search.apexes += 1
            search.candidates += len(cams)
            theta, phi = look_at(cams, q[None, :])
            keep = passing(np.ones(len(cams), dtype=bool),
                           (cams[:, 2] >= params.arm_min_height) & (cams[:, 2] <= params.arm_max_height), "arm_height")
            if history is not None:
                vps = np.column_stack([cams, theta, phi])
                keep = passing(keep, ~history.is_blocked(obs.instance, vps), "history")
            keep = passing(keep, around.clear_of_surface(cams), "too_close")
            keep = passing(keep, around.outside_object(cams), "inside_object")
            keep = passing(keep, around.over_free_floor(cams), "not_over_free_floor")
            idx = np.nonzero(keep)[0]
            if idx.size:
                sight = around.sight_clear(cams[idx], q)
                rejected["line_of_sight"] += int(np.count_nonzero(~sight))
                idx = idx[sight]
            if idx.size == 0:
                continue
            f, _, _ = camera_frames(theta[idx], phi[idx])
            base, has = _select_bases(cams[idx], f, planning, allowed, obstacles, box, params)
            rejected["no_base_cell"] += int(np.count_nonzero(~has))
            idx, base = idx[has], base[has]
            if idx.size == 0:
                continue
            vis = visible_points(cams[idx], theta[idx], phi[idx], cloud, normals, params)
            cov = vis @ scores
            b = int(np.argmax(cov))
            chosen = (q, cams[idx[b]], theta[idx[b]], phi[idx[b]], base[b], vis[b], float(cov[b]), idx.size)
            break
        if chosen is None:
            break
        q, cam, th, ph, base, covered, cov, reachable = chosen
        if cov < min_cov:
            rejected["low_coverage"] += reachable
            break
        neighbours = _neighbour_views(q, cam, float(th), float(ph), base, around)
        if params.neighbour_coverage and len(neighbours):
            covered = covered | visible_points(neighbours[:, :3], neighbours[:, 3], neighbours[:, 4], cloud, normals,
                                               params).any(axis=0)
            cov = float(scores[covered].sum())
        scores[covered] = 0.0
        bt = float(np.mod(np.arctan2(cam[1] - base[1], cam[0] - base[0]), _TWO_PI))
        viewpoint = (float(cam[0]), float(cam[1]), float(cam[2]), float(th), float(ph))
        tasks.append(
            ReconstructionTask(
                instance=int(obs.instance),
                base_x=float(base[0]),
                base_y=float(base[1]),
                base_theta=0.0 if bt >= _TWO_PI else bt,
                viewpoint=viewpoint,
                target=(float(q[0]), float(q[1]), float(q[2])),
                coverage=cov,
                score_points=int(np.count_nonzero(covered & (sc.scores > 0))),
                views=(viewpoint, *(tuple(float(v) for v in n) for n in neighbours)),
            )
        )
    return tasks, search


def generate_reconstruction_tasks(
    objects: Sequence[ObjectObservation],
    completer: CompleterLike,
    planning: PlanningGrid,
    params: ReconstructionParams | None = None,
    history: ViewpointHistory | None = None,
    occupancy: OccupancyGrid | None = None,
) -> ReconstructionResult:
    """Assess every object and generate reconstruction tasks for the incomplete ones.

    Objects are ranked by mean incompleteness (highest first, ties by instance id);
    the first ``max_objects_per_round`` incomplete ones get up to
    ``max_tasks_per_object`` tasks each.  ``occupancy`` (fine grid), when given, is used
    for the camera-in-obstacle, line-of-sight and arm-through-wall checks instead of
    the planning grid's coarse state.  Deterministic: same input, same output.
    """
    p = params or ReconstructionParams()
    obstacles = _Obstacles.build(planning, occupancy)
    scored: list[tuple[ObjectObservation, ObjectScores | str]] = [(o, score_object(o, completer, p)) for o in objects]
    verdicts: dict[int, ObjectAssessment] = {}
    ranked: list[tuple[ObjectObservation, ObjectScores]] = []
    for o, sc in scored:
        n_pts = int(np.asarray(o.points).reshape(-1, 3).shape[0])
        if isinstance(sc, str):
            verdicts[id(o)] = ObjectAssessment(int(o.instance), o.category, 1.0, False, n_pts, 0, 0.0, sc)
            continue
        incomplete_share = sc.mean_score if p.completeness_test == "mean_score" else 1.0 - sc.completeness
        complete = incomplete_share < p.tau
        reason = "complete" if complete else "incomplete"
        if not complete and history is not None and history.no_more_tasks(o.instance):
            reason = "given_up"
        verdicts[id(o)] = ObjectAssessment(
            int(o.instance), o.category, sc.mean_score, complete, n_pts, 0, sc.completeness, reason
        )
        if reason == "incomplete":
            ranked.append((o, sc))
    ranked.sort(key=lambda t: (-t[1].mean_score, int(t[0].instance)))
    limit = len(ranked) if p.max_objects_per_round is None else p.max_objects_per_round
    tasks: list[ReconstructionTask] = []
    for rank, (o, sc) in enumerate(ranked):
        v = verdicts[id(o)]
        if rank >= limit:
            verdicts[id(o)] = replace(v, reason="not_selected")
            continue
        obj_tasks, search = _select_viewpoints(o, sc, planning, obstacles, history, p)
        tasks.extend(obj_tasks)
        verdicts[id(o)] = replace(v, n_tasks=len(obj_tasks), view_search=search)
    assessed = sorted(
        (verdicts[id(o)] for o, sc in scored if not isinstance(sc, str)),
        key=lambda a: (-a.mean_score, a.instance),
    )
    unscored = [verdicts[id(o)] for o, sc in scored if isinstance(sc, str)]
    return ReconstructionResult(tasks=tasks, objects=assessed + unscored)
