"""Turn a user's own mesh plus a labels file into a `Scene` (`Scene.from_mesh`).

Labels file format (JSON)::

    {
      "objects": [
        {"instance": 1, "category": "chair", "room": "kitchen"},   # room optional
        {"instance": 2, "category": "my_statue"}                   # any label is allowed
      ],
      "triangle_instance": "labels.npy",      # per-face int array (path relative to this
                                              # JSON file), or the per-face list inline
      "start_poses": [[x, y, theta], ...],    # optional; found automatically if missing
      "name": "my_flat",                      # optional
      "wall_height": 2.7                      # optional; default: mesh top
    }

`triangle_instance` has one entry per mesh face in file order: 0 for structure, the
object's instance id otherwise.  The mesh must be metric and z-up; it is shifted so its
lowest point is z = 0.  Structure faces are classified by geometry: upward normals near
the bottom -> floor, downward normals near the top -> ceiling, everything else -> wall.
Normals must point out of solids (consistent winding) for the free-space grid.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .exposure import sample_exposed_instances
from .ground_truth import reachable_from, select_start_poses
from .mesh_io import read_mesh
from .model import CLASS_CEILING, CLASS_FLOOR, CLASS_OBJECT, CLASS_WALL, Scene, SceneError, SceneObject

STRUCTURE_BAND = 0.1


def classify_structure(vertices: np.ndarray, triangles: np.ndarray, triangle_instance: np.ndarray) -> np.ndarray:
    """Per-face class: objects -> 3; structure by normal and height (see module docstring)."""
    tri = vertices[triangles].astype(np.float64)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nz = n[:, 2] / np.maximum(np.linalg.norm(n, axis=1), 1e-12)
    cz = tri[:, :, 2].mean(axis=1)
    zmin, zmax = float(vertices[:, 2].min()), float(vertices[:, 2].max())
    cls = np.full(len(triangles), CLASS_WALL, dtype=np.uint8)
    cls[(nz > 0.9) & (cz < zmin + STRUCTURE_BAND)] = CLASS_FLOOR
    cls[(nz < -0.9) & (cz > zmax - 2 * STRUCTURE_BAND)] = CLASS_CEILING
    cls[triangle_instance > 0] = CLASS_OBJECT
    return cls


def _load_labels(labels_path: Path, n_faces: int) -> dict[str, Any]:
    try:
        data = json.loads(Path(labels_path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise SceneError(f"cannot read labels file {labels_path}: {exc}") from exc
    if not isinstance(data, dict) or "objects" not in data or "triangle_instance" not in data:
        raise SceneError(f"{labels_path}: needs 'objects' and 'triangle_instance'")
    ti = data["triangle_instance"]
    if isinstance(ti, str):
        arr_path = (Path(labels_path).parent / ti).resolve()
        try:
            arr = np.load(arr_path)
        except (OSError, ValueError) as exc:
            raise SceneError(f"cannot read per-face labels {arr_path}: {exc}") from exc
    else:
        arr = np.asarray(ti)
    arr = np.asarray(arr).reshape(-1)
    if arr.shape != (n_faces,) or not np.issubdtype(arr.dtype, np.integer) or (arr < 0).any():
        raise SceneError(f"{labels_path}: triangle_instance must be {n_faces} non-negative ints, "
                         f"got shape {arr.shape} dtype {arr.dtype}")
    data["triangle_instance"] = arr.astype(np.int32)
    return data


def scene_from_mesh(
    mesh_path: Path,
    labels_path: Path,
    *,
    name: str | None = None,
    seed: int = 0,
    samples_per_object: int = 10_000,
    num_start_poses: int = 8,
) -> Scene:
    """Build a `Scene` from a mesh file (.ply/.obj) and a labels JSON (see module docstring)."""
    mesh_path = Path(mesh_path)
    if not mesh_path.is_file():
        raise SceneError(f"mesh file {mesh_path} does not exist")
    try:
        vertices, triangles = read_mesh(mesh_path)
    except Exception as exc:  # noqa: BLE001 - any reader failure means a bad mesh
        raise SceneError(f"cannot read mesh {mesh_path}: {exc}") from exc
    if len(triangles) == 0:
        raise SceneError(f"mesh {mesh_path} has no faces")
    labels = _load_labels(Path(labels_path), len(triangles))
    tri_inst = labels["triangle_instance"]
    vertices = vertices.astype(np.float32).copy()
    vertices[:, 2] -= vertices[:, 2].min()
    objects_json = labels["objects"]
    objects = []
    for entry in objects_json:
        try:
            inst = int(entry["instance"])
            category = str(entry["category"])
        except (KeyError, TypeError, ValueError) as exc:
            raise SceneError(f"{labels_path}: bad object entry {entry!r}") from exc
        faces = triangles[tri_inst == inst]
        if len(faces) == 0:
            raise SceneError(f"{labels_path}: object {inst} has no faces")
        pts = vertices[faces.ravel()]
        objects.append(SceneObject(inst, category, str(entry.get("room", "")), pts.min(axis=0), pts.max(axis=0)))
    known = {o.instance_id for o in objects}
    unknown = set(np.unique(tri_inst[tri_inst > 0]).tolist()) - known
    if unknown:
        raise SceneError(f"{labels_path}: faces labelled with undeclared instances {sorted(unknown)[:5]}")
    rng = np.random.default_rng(seed)
    wall_height = float(labels.get("wall_height", vertices[:, 2].max()))
    scene = Scene(
        name=str(name or labels.get("name") or mesh_path.stem), vertices=vertices, triangles=triangles,
        triangle_instance=tri_inst, triangle_class=classify_structure(vertices, triangles, tri_inst),
        objects=objects, start_poses=np.zeros((0, 3)), gt_samples={}, size_class="custom", seed=seed,
        wall_height=wall_height,
    )
    if "start_poses" in labels and labels["start_poses"] is not None:
        poses = np.asarray(labels["start_poses"], dtype=np.float64)
        if poses.ndim != 2 or poses.shape[1] != 3 or len(poses) == 0:
            raise SceneError(f"{labels_path}: start_poses must be a list of [x, y, theta]")
    else:
        grid = scene.ground_truth()
        try:
            poses = select_start_poses(grid, num_start_poses, rng)
        except ValueError as exc:
            raise SceneError(f"{mesh_path}: {exc}") from exc
    scene.start_poses = np.ascontiguousarray(poses)
    for grid in scene._grids.values():
        grid.reachable = reachable_from(grid, scene.start_poses[:1, :2])
    scene.gt_samples = sample_exposed_instances(scene, [o.instance_id for o in objects], rng, samples_per_object)
    return scene
