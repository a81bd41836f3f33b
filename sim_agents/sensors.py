"""Simulated depth cameras and 2D lidar by ray casting a triangle-mesh scene with Open3D.

Why one ``cast_rays`` call per frame: the Embree-backed ``RaycastingScene`` is fast only in bulk, so all
pixel/beam rays are built as one NumPy array and cast together; there are no per-pixel Python loops.

Conventions (shared with the center, which back-projects with an equivalent of :func:`depth_to_points`):

* World: metres, z up, floor at z = 0. Robot yaw ``theta`` is measured from +x toward +y.
* Camera frame (OpenCV): x right, y down, z forward (optical axis). ``world_from_camera`` is the 4x4
  camera-to-world SE(3) transform (its columns 0..2 are the camera x, y, z axes in world coordinates).
* Pixels: ``(u, v)`` = (column, row), centres at integer coordinates, intrinsics from
  :meth:`CameraSpec.intrinsics`. Depth is **z-depth along the optical axis** (not ray length), float32
  metres, 0 = no return (no hit, or outside ``[min_range_m, max_range_m]``).
* Instance image: int32, -1 = no return, 0 = structure (floor/walls/ceiling), >= 1 = object instance.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import open3d as o3d

from sim_agents.noise import apply_depth_noise
from sim_agents.params import BodySpec, CameraSpec, LidarSpec, NoiseSpec

__all__ = [
    "RaycastTarget",
    "DepthRender",
    "LidarRender",
    "look_pose",
    "head_camera_pose",
    "hand_camera_pose",
    "camera_rays",
    "camera_ray_directions",
    "camera_in_solid",
    "render_depth",
    "render_depth_scene",
    "depth_to_uint16_mm",
    "uint16_mm_to_depth",
    "depth_to_points",
    "scan_lidar",
    "lidar_angles",
    "tilt_sweep_angles",
]

_NO_HIT = np.uint32(0xFFFFFFFF)


class RaycastTarget(Protocol):
    """What the renderers need from a scene (``sim_agents.scenes.Scene`` satisfies it)."""

    triangle_instance: np.ndarray

    def raycasting_scene(self) -> o3d.t.geometry.RaycastingScene: ...


@dataclass(frozen=True)
class DepthRender:
    """One rendered depth frame (see module docstring for conventions)."""

    depth_m: np.ndarray  # float32 (H, W), 0 = no return
    instance: np.ndarray  # int32 (H, W), -1 none, 0 structure, >=1 object
    world_from_camera: np.ndarray  # float64 (4, 4)
    backface_pixels: int = 0
    """Rays whose first hit was a back face (no return): the inside of a solid, or a ray that slipped
    through a seam between two faces (one pixel in a frame, now and then, in the two-room scene)."""
    in_solid: bool = False
    """The camera is inside a solid (:func:`camera_in_solid`): the frame has no returns."""


@dataclass(frozen=True)
class LidarRender:
    """One planar scan: beam angles in the robot frame and ranges (inf = no return)."""

    angles: np.ndarray  # float32 (n,), radians, 0 = robot heading, CCW positive
    ranges: np.ndarray  # float32 (n,), metres, np.inf = no return within [min_range, max_range]


# --------------------------------------------------------------------------------------------- poses


def look_pose(position: np.ndarray, yaw: float, pitch: float) -> np.ndarray:
    """``world_from_camera`` for an OpenCV camera at ``position`` looking along ``yaw`` (from +x toward
    +y) tilted by ``pitch`` (positive = up), with no roll (camera x axis stays horizontal)."""
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    forward = np.array([cy * cp, sy * cp, sp])
    right = np.array([sy, -cy, 0.0])
    down = np.cross(forward, right)
    t = np.eye(4)
    t[:3, 0], t[:3, 1], t[:3, 2] = right, down, forward
    t[:3, 3] = np.asarray(position, dtype=np.float64).reshape(3)
    return t


def head_camera_pose(x: float, y: float, theta: float, tilt_rad: float, spec: BodySpec) -> np.ndarray:
    """Head camera at ``(x, y, spec.head_camera_height)`` looking along heading ``theta``, tilted by
    ``tilt_rad`` (positive = up; not clamped -- the caller keeps it in ``spec.head_tilt_range_rad``)."""
    return look_pose(np.array([x, y, spec.head_camera_height]), theta, tilt_rad)


def hand_camera_pose(x: float, y: float, z: float, theta: float, phi: float) -> np.ndarray:
    """Hand camera at a 5-DOF viewpoint: position ``(x, y, z)``, yaw ``theta``, elevation ``phi`` in
    [-pi/2, pi/2] (positive = looking up)."""
    if not -math.pi / 2 - 1e-9 <= phi <= math.pi / 2 + 1e-9:
        raise ValueError(f"phi must be in [-pi/2, pi/2], got {phi}")
    return look_pose(np.array([x, y, z]), theta, phi)


# ------------------------------------------------------------------------------------------- cameras


def _check_pose(world_from_camera: np.ndarray) -> np.ndarray:
    t = np.asarray(world_from_camera, dtype=np.float64)
    if t.shape != (4, 4):
        raise ValueError(f"world_from_camera must be 4x4, got shape {t.shape}")
    return t


def camera_ray_directions(spec: CameraSpec) -> np.ndarray:
    """Camera-frame ray directions ``((u-cx)/fx, (v-cy)/fy, 1)`` as float64 (H, W, 3) (a fresh copy).

    Directions are deliberately *not* normalised: their optical-axis component is 1, so the parametric
    hit distance of a ray is directly its z-depth.
    """
    return _directions_cached(spec).copy()


@functools.lru_cache(maxsize=32)
def _directions_cached(spec: CameraSpec) -> np.ndarray:
    fx, fy, cx, cy = spec.intrinsics()
    u = (np.arange(spec.width, dtype=np.float64) - cx) / fx
    v = (np.arange(spec.height, dtype=np.float64) - cy) / fy
    d = np.empty((spec.height, spec.width, 3), dtype=np.float64)
    d[..., 0] = u[None, :]
    d[..., 1] = v[:, None]
    d[..., 2] = 1.0
    d.flags.writeable = False
    return d


@functools.lru_cache(maxsize=32)
def _directions_flat32(spec: CameraSpec) -> np.ndarray:
    d = np.ascontiguousarray(_directions_cached(spec).reshape(-1, 3), dtype=np.float32)
    d.flags.writeable = False
    return d


def _camera_rays_np(spec: CameraSpec, world_from_camera: np.ndarray) -> np.ndarray:
    t = _check_pose(world_from_camera)
    rays = np.empty((spec.height * spec.width, 6), dtype=np.float32)
    rays[:, :3] = t[:3, 3]
    # rotate the cached camera-frame directions column by column: a (N, 3) @ (3, 3) product is too
    # thin for BLAS to pay off and competes for threads with Open3D's ray caster
    d = _directions_flat32(spec)
    r = t[:3, :3].astype(np.float32)
    out = rays[:, 3:]
    np.multiply(d[:, 0:1], r[:, 0], out=out)
    out += d[:, 1:2] * r[:, 1]
    out += d[:, 2:3] * r[:, 2]
    return rays.reshape(spec.height, spec.width, 6)


def camera_rays(spec: CameraSpec, world_from_camera: np.ndarray) -> o3d.core.Tensor:
    """World-frame rays (H, W, 6) = (origin, direction) for Open3D ``cast_rays``.

    Directions have unit optical-axis component (not unit length), so ``t_hit`` equals z-depth.
    """
    return o3d.core.Tensor(_camera_rays_np(spec, world_from_camera))


def _probe_directions(count: int = 26) -> np.ndarray:
    """(count, 3) float32 unit directions spread evenly over the sphere (a Fibonacci spiral that skips the
    poles and starts off-axis, so that no probe runs exactly along an axis-aligned edge of the scene)."""
    k = np.arange(count, dtype=np.float64)
    z = 1.0 - (2.0 * k + 1.0) / count
    r = np.sqrt(1.0 - z * z)
    phi = 0.5 + k * np.pi * (3.0 - np.sqrt(5.0))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1).astype(np.float32)


_PROBES = _probe_directions()
_PROBES_INSIDE = 2  # back faces among the probes that mean "inside": one could be a ray slipping through a seam


def camera_in_solid(rc: o3d.t.geometry.RaycastingScene, position: np.ndarray) -> bool:
    """Whether ``position`` lies inside a closed solid of the scene: at least two of 26 probe rays cast from
    it all round meet a back face first.

    Why probes and not the parity of crossings (``compute_occupancy``): the scene's solids interpenetrate
    (legs into table tops, walls into walls), which breaks parity -- it called 5 % of free points inside.
    The probes called none of 50 000 free points (the two-room scene and nine generated ones) inside,
    and all of 30 000 points 1 cm within a furniture part. Several probes are needed because one can
    leave through a face shared with a neighbouring solid and meet that one's front face; two must agree
    because one can slip through a seam."""
    rays = np.empty((len(_PROBES), 6), dtype=np.float32)
    rays[:, :3] = np.asarray(position, dtype=np.float32).reshape(3)
    rays[:, 3:] = _PROBES
    ans = rc.cast_rays(o3d.core.Tensor(rays))
    hit = np.isfinite(ans["t_hit"].numpy())
    facing = np.einsum("ij,ij->i", _PROBES, ans["primitive_normals"].numpy())
    return int(np.count_nonzero(hit & (facing > 0.0))) >= _PROBES_INSIDE


def render_depth(
    rc: o3d.t.geometry.RaycastingScene,
    triangle_instance: np.ndarray,
    spec: CameraSpec,
    world_from_camera: np.ndarray,
    rng: np.random.Generator | None = None,
    noise: NoiseSpec | None = None,
) -> DepthRender:
    """Render z-depth and per-pixel instance ids with one ``cast_rays`` call.

    ``rc`` must contain the whole scene mesh as a single geometry so ``primitive_ids`` index
    ``triangle_instance``. If ``noise`` is given and enabled, :func:`sim_agents.noise.apply_depth_noise`
    is applied (``rng`` is then required); pixels that lose their return get instance -1.

    A camera inside a solid -- a hand camera pushed into a bed, say -- measures nothing: a real camera
    cannot be there, and rendering the solid's inside would put surface into the map that no sensor can
    see (and that the ground truth, :mod:`sim_agents.scenes.exposure`, rightly leaves out). The scene is
    made of closed, outward-wound solids, so a ray from free space meets a back face first only where it
    slips through a seam (none in 27 million rays from free poses of nine generated scenes): such a pixel
    has no return. Whether the camera is inside a solid is decided by probe rays cast all round from it
    (:func:`camera_in_solid`), not by the frame's own rays, which can miss it where two solids share a
    face (a mattress on its frame: looking up from inside the frame, every ray meets the mattress's
    coplanar underside, a front face); the frame then has no returns (:attr:`DepthRender.in_solid`).
    """
    t = _check_pose(world_from_camera)
    tri_inst = np.asarray(triangle_instance, dtype=np.int32)
    rays = _camera_rays_np(spec, t)
    ans = rc.cast_rays(o3d.core.Tensor(rays))
    t_hit = ans["t_hit"].numpy()
    prim = ans["primitive_ids"].numpy()
    # z = t_hit * (dir . optical_axis); the camera-frame z component of every direction is 1.
    axis = t[:3, 2]
    depth = (t_hit * (rays[..., 3:].reshape(-1, 3) @ axis.astype(np.float32)).reshape(t_hit.shape)).astype(
        np.float32
    )
    hit = (prim != _NO_HIT) & np.isfinite(depth)
    normals = ans["primitive_normals"].numpy()
    back = hit & (np.einsum("hwj,hwj->hw", rays[..., 3:], normals) > 0.0)
    hit &= ~back
    inside = camera_in_solid(rc, t[:3, 3])
    if inside:
        hit[:] = False
    hit &= (depth >= spec.min_range_m) & (depth <= spec.max_range_m)
    depth = np.where(hit, depth, 0.0).astype(np.float32)
    instance = np.full(prim.shape, -1, dtype=np.int32)
    instance[hit] = tri_inst[prim[hit].astype(np.intp)]
    if noise is not None and noise.enabled:
        if rng is None:
            raise ValueError("render_depth: an rng is required when noise is enabled")
        depth = apply_depth_noise(depth, noise, rng, spec.min_range_m, spec.max_range_m)
        instance = np.where(depth > 0.0, instance, -1).astype(np.int32)
    return DepthRender(depth_m=depth, instance=instance, world_from_camera=t, backface_pixels=int(back.sum()),
                       in_solid=inside)


def render_depth_scene(
    scene: RaycastTarget,
    spec: CameraSpec,
    world_from_camera: np.ndarray,
    rng: np.random.Generator | None = None,
    noise: NoiseSpec | None = None,
) -> DepthRender:
    """Convenience wrapper for a scene object. Calls ``scene.raycasting_scene()`` -- cache the
    ``RaycastingScene`` and use :func:`render_depth` in hot loops if that call is not cached."""
    return render_depth(scene.raycasting_scene(), scene.triangle_instance, spec, world_from_camera, rng, noise)


def depth_to_uint16_mm(depth_m: np.ndarray, depth_unit_m: float = 0.001) -> np.ndarray:
    """Metres -> uint16 in ``depth_unit_m`` units (mm by default), rounded; 0 stays 0, values beyond the
    uint16 range (65.535 m at mm) and non-finite values become 0 (no return)."""
    d = np.asarray(depth_m, dtype=np.float64)
    q = np.rint(d / depth_unit_m)
    ok = np.isfinite(q) & (q > 0) & (q <= np.iinfo(np.uint16).max)
    return np.where(ok, q, 0).astype(np.uint16)


def uint16_mm_to_depth(depth_u16: np.ndarray, depth_unit_m: float = 0.001) -> np.ndarray:
    """uint16 depth (``depth_unit_m`` units) -> float32 metres; 0 stays 0."""
    return (np.asarray(depth_u16, dtype=np.float64) * depth_unit_m).astype(np.float32)


def depth_to_points(
    depth_m: np.ndarray, spec: CameraSpec, world_from_camera: np.ndarray, stride: int = 1
) -> np.ndarray:
    """Back-project valid pixels (depth > 0) of a z-depth image to world points, float64 (N, 3).

    Exact inverse of :func:`render_depth`: point = C + R @ (((u-cx)/fx) z, ((v-cy)/fy) z, z), pixels in
    row-major order over ``[::stride, ::stride]``.
    """
    if not isinstance(stride, int) or stride < 1:
        raise ValueError(f"stride must be a positive int, got {stride!r}")
    d = np.asarray(depth_m)
    if d.shape != (spec.height, spec.width):
        raise ValueError(f"depth shape {d.shape} does not match spec ({spec.height}, {spec.width})")
    t = _check_pose(world_from_camera)
    dirs = camera_ray_directions(spec)[::stride, ::stride]
    z = d[::stride, ::stride].astype(np.float64)
    valid = np.isfinite(z) & (z > 0.0)
    pts_cam = dirs[valid] * z[valid][:, None]
    return pts_cam @ t[:3, :3].T + t[:3, 3]


# --------------------------------------------------------------------------------------------- lidar


def lidar_angles(spec: LidarSpec) -> np.ndarray:
    """Beam angles (robot frame, radians, float64) centred on the heading; a full 360 deg scan spans
    [-pi, pi) without duplicating the first beam."""
    fov = math.radians(spec.fov_deg)
    n = spec.num_beams
    if spec.fov_deg >= 360.0:
        return -math.pi + np.arange(n) * (2.0 * math.pi / n)
    if n == 1:
        return np.zeros(1)
    return np.linspace(-fov / 2.0, fov / 2.0, n)


def scan_lidar(
    rc: o3d.t.geometry.RaycastingScene,
    lidar_spec: LidarSpec,
    x: float,
    y: float,
    theta: float,
    rng: np.random.Generator | None = None,
) -> LidarRender:
    """Horizontal scan from ``(x, y, lidar_spec.height)`` with heading ``theta``.

    Ranges are Euclidean; returns closer than ``min_range`` or farther than ``max_range`` are inf. With an
    ``rng``, Gaussian noise of ``noise_std`` is added to valid ranges (noisy values are kept >= 0 and
    re-checked against ``max_range``); without one the scan is exact.
    """
    ang = lidar_angles(lidar_spec)
    world = ang + theta
    rays = np.empty((ang.size, 6), dtype=np.float32)
    rays[:, 0], rays[:, 1], rays[:, 2] = x, y, lidar_spec.height
    rays[:, 3], rays[:, 4], rays[:, 5] = np.cos(world), np.sin(world), 0.0
    r = rc.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64)
    valid = np.isfinite(r) & (r >= lidar_spec.min_range) & (r <= lidar_spec.max_range)
    if rng is not None and lidar_spec.noise_std > 0.0:
        r = np.maximum(r + rng.normal(0.0, lidar_spec.noise_std, size=r.shape), 0.0)
        valid &= r <= lidar_spec.max_range
    ranges = np.where(valid, r, np.inf).astype(np.float32)
    return LidarRender(angles=ang.astype(np.float32), ranges=ranges)


def tilt_sweep_angles(spec: BodySpec, n: int) -> np.ndarray:
    """``n`` head tilts (radians, ascending) evenly spanning ``spec.head_tilt_range_deg`` inclusive;
    ``n == 1`` gives the level tilt (0) clipped into the range. Used by the explorer's tilt sweep."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be a positive int, got {n!r}")
    lo, hi = spec.head_tilt_range_rad
    if n == 1:
        return np.array([min(max(0.0, lo), hi)])
    return np.linspace(lo, hi, n)
