"""Ground-truth object surface as a sensor could ever see it: area-uniform samples of *observable* surface.

Why: generated furniture is a union of closed parts (boxes, cylinders) that rests on the floor and
often stands against a wall. Sampling every face of every part counts surface no sensor can observe —
the underside of a box standing on the floor, the top of a leg buried in the table top, the back of a
sofa 15 cm from the wall — so O-Comp against such samples caps well below 100 % for any planner, and the
cap differs per object. A real scanned ground-truth model holds none of that surface either. This module
keeps a sample only when a camera could stand in free space and see it:

* the sample is pushed ``offset`` metres out along its face normal (a point on a face pressed against
  another solid lands inside that solid);
* ``rays`` directions are cast within ``max_incidence_deg`` of the normal (depth cameras return little
  at more grazing angles); the sample is observable when at least one of them runs ``min_free`` metres
  (the hand camera's minimum range: no camera sees anything closer) before it meets a *front* face — a
  first hit on a back face means the pushed point lies inside a closed solid — or escapes the mesh
  altogether above floor level;
* and a camera could stand on the free part of that ray (from ``min_free`` to its hit) at least
  ``camera_clearance`` above the floor: no camera sits on the floor (the body's arm reaches down to 0.1 m).
  Without it the underside of a bed frame 12 cm up counted as seen — its rays run down to the floor 0.2 m
  off, where a camera would stand 5 cm high — and made 28 % of a bed's samples, so no planner got a bed
  past ~72 %.

This is geometry only but for that clearance (it works for user meshes with consistent outward winding
too); it does not ask whether a robot can bring a camera there — that is the planner's job, and what
O-Comp then measures.
On generated scenes about a fifth of the faces' area is unobservable (19 % over small and medium
seeds 0-2: sofas and beds against walls the most, tables the least).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .sampling import DEFAULT_SAMPLES_PER_OBJECT, sample_surface_faces

if TYPE_CHECKING:
    from .model import Scene

EXPOSURE_RAYS = 24
EXPOSURE_OFFSET_M = 1e-3
EXPOSURE_MIN_FREE_M = 0.2
EXPOSURE_MAX_INCIDENCE_DEG = 70.0
EXPOSURE_CAMERA_CLEARANCE_M = 0.1
_FIRST_SHARE = 0.8  # typical observable share of generated furniture
_MARGIN = 1.1
_MAX_ROUNDS = 4


def cone_directions(count: int, max_deg: float = EXPOSURE_MAX_INCIDENCE_DEG) -> np.ndarray:
    """(count,3) unit directions spread evenly by solid angle within ``max_deg`` of +z (Fibonacci spiral,
    the pole first)."""
    k = np.arange(count, dtype=np.float64)
    z = 1.0 - (1.0 - np.cos(np.radians(max_deg))) * k / count  # from the normal out towards the cone's rim
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = k * np.pi * (3.0 - np.sqrt(5.0))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _frames(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents per normal, so that (t1, t2, n) is orthonormal."""
    helper = np.where(np.abs(normals[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    t1 = np.cross(normals, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return t1, np.cross(normals, t1)


def exposed_mask(
    scene: Scene,
    points: np.ndarray,
    normals: np.ndarray,
    rays: int = EXPOSURE_RAYS,
    offset: float = EXPOSURE_OFFSET_M,
    min_free: float = EXPOSURE_MIN_FREE_M,
    max_incidence_deg: float = EXPOSURE_MAX_INCIDENCE_DEG,
    floor_z: float = 0.0,
    camera_clearance: float = EXPOSURE_CAMERA_CLEARANCE_M,
) -> np.ndarray:
    """Which surface points (N,3) with outward normals (N,3) a camera could see (module docstring)."""
    import open3d as o3d

    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    local = cone_directions(rays, max_incidence_deg)
    t1, t2 = _frames(normals)
    origins = points + offset * normals
    above_floor = origins[:, 2] > floor_z
    seen = np.zeros(len(points), dtype=bool)
    rc = scene.raycasting_scene()
    # the same any-of-the-rays test, cast in stages: most visible points pass on the normal itself, so
    # only the rest get the next directions (several times fewer rays than casting all of them at once)
    for lo, hi in ((0, 1), (1, 4), (4, rays)):
        todo = np.flatnonzero(~seen)
        if hi <= lo or len(todo) == 0:
            continue
        d = local[lo:hi]
        dirs = (d[None, :, 0:1] * t1[todo, None, :] + d[None, :, 1:2] * t2[todo, None, :]
                + d[None, :, 2:3] * normals[todo, None, :])  # (n, k, 3)
        org = np.broadcast_to(origins[todo, None, :], dirs.shape)
        batch = np.concatenate([org, dirs], axis=2).reshape(-1, 6).astype(np.float32)
        hits = rc.cast_rays(o3d.core.Tensor(batch))
        t_hit = hits["t_hit"].numpy().reshape(len(todo), hi - lo)
        hit_normals = hits["primitive_normals"].numpy().reshape(len(todo), hi - lo, 3)
        missed = ~np.isfinite(t_hit)
        front = np.einsum("nkj,nkj->nk", dirs, hit_normals) < 0.0
        free = (front & (t_hit >= min_free)) | (missed & above_floor[todo, None])
        # the ray's height is linear in its length: the highest camera spot on [min_free, hit) is at one end
        oz, dz = origins[todo, None, 2], dirs[:, :, 2]
        far = oz + np.where(missed, 1e6, t_hit) * dz
        room = np.maximum(oz + min_free * dz, np.where(dz > 0.0, far, -np.inf)) >= floor_z + camera_clearance
        free &= room
        seen[todo] = free.any(axis=1)
    return seen


def sample_exposed_instances(
    scene: Scene,
    instance_ids: list[int],
    rng: np.random.Generator,
    samples_per_object: int = DEFAULT_SAMPLES_PER_OBJECT,
) -> dict[int, np.ndarray]:
    """Ground-truth samples (float32, same count per object) uniform by area on each object's exposed surface.

    Draws candidates area-uniformly on the object's triangles, keeps the exposed ones and subsamples them;
    an object with hardly any exposed surface (fully enclosed) keeps what it has, and one with none keeps
    its plain samples so that it still counts in the metrics (a scene bug, not a planner's fault).
    """
    normals = scene.triangle_normals().astype(np.float64)
    order = np.argsort(scene.triangle_instance, kind="stable")
    sorted_ids = scene.triangle_instance[order]
    out: dict[int, np.ndarray] = {}
    for inst in instance_ids:
        lo, hi = np.searchsorted(sorted_ids, [inst, inst + 1])
        tri_idx = order[lo:hi]
        if len(tri_idx) == 0 or samples_per_object <= 0:
            out[int(inst)] = np.zeros((0, 3), dtype=np.float32)
            continue
        tris = scene.triangles[tri_idx]
        kept: list[np.ndarray] = []
        have = drawn = 0
        plain = None
        for _ in range(_MAX_ROUNDS):
            share = max(have / drawn, 0.25) if drawn else _FIRST_SHARE  # exposed share seen so far
            want = int(np.ceil(_MARGIN * (samples_per_object - have) / share))
            pts, picks = sample_surface_faces(scene.vertices, tris, want, rng)
            plain = pts if plain is None else plain
            ok = exposed_mask(scene, pts, normals[tri_idx[picks]])
            kept.append(pts[ok])
            have += int(ok.sum())
            drawn += want
            if have >= samples_per_object:
                break
        pool = np.concatenate(kept) if have else plain[:samples_per_object]
        if len(pool) > samples_per_object:
            pool = pool[rng.choice(len(pool), samples_per_object, replace=False)]
        out[int(inst)] = pool.astype(np.float32)
    return out
