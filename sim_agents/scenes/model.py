"""The `Scene` container: one single-floor indoor world with its ground truth.

A scene is a single triangle mesh (z up, floor at z = 0, metres) with per-triangle
instance and structure labels, the object list, robot start poses and area-uniform
ground-truth surface samples per object.  The simulator's sensors ray cast against
`Scene.raycasting_scene()` and map `primitive_ids` back to instances with
`Scene.instance_of_primitive`; evaluation compares reconstructions with `gt_samples`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .mesh_io import read_mesh, write_ply

if TYPE_CHECKING:
    import open3d

    from .ground_truth import GroundTruthGrid

FORMAT_VERSION = 1
CATEGORIES: tuple[str, ...] = ("table", "chair", "sofa", "bed", "shelf", "desk", "cabinet", "lamp", "plant")
SIZE_CLASSES: tuple[str, ...] = ("small", "medium", "large", "xlarge", "custom")

CLASS_FLOOR = 0
CLASS_WALL = 1
CLASS_CEILING = 2
CLASS_OBJECT = 3
STRUCTURE_INSTANCE = 0
INVALID_PRIMITIVE = 0xFFFFFFFF

MESH_FILE = "mesh.ply"
LABELS_FILE = "labels.npz"
META_FILE = "scene.json"
GT_DIR = "gt"


class SceneError(ValueError):
    """A scene folder, mesh or labels file is missing, malformed or inconsistent."""


def _vec3(value: Any, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise SceneError(f"{what} must be 3 finite numbers, got {value!r}")
    return arr


@dataclass
class SceneObject:
    """One labelled object instance with its axis-aligned bounding box."""

    instance_id: int
    category: str
    room: str
    bbox_min: np.ndarray
    bbox_max: np.ndarray

    def __post_init__(self) -> None:
        self.instance_id = int(self.instance_id)
        if self.instance_id < 1:
            raise SceneError(f"object instance ids start at 1, got {self.instance_id}")
        if not isinstance(self.category, str) or not self.category:
            raise SceneError(f"object {self.instance_id} needs a category name")
        self.bbox_min = _vec3(self.bbox_min, "bbox_min")
        self.bbox_max = _vec3(self.bbox_max, "bbox_max")
        if np.any(self.bbox_max < self.bbox_min):
            raise SceneError(f"object {self.instance_id}: bbox_max < bbox_min")

    @property
    def center(self) -> np.ndarray:
        """Bounding-box centre (3,)."""
        return 0.5 * (self.bbox_min + self.bbox_max)

    @property
    def size(self) -> np.ndarray:
        """Bounding-box extent (3,)."""
        return self.bbox_max - self.bbox_min

    def to_json(self) -> dict[str, Any]:
        return {
            "instance_id": self.instance_id,
            "category": self.category,
            "room": self.room,
            "bbox_min": [float(v) for v in self.bbox_min],
            "bbox_max": [float(v) for v in self.bbox_max],
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> SceneObject:
        try:
            return cls(int(data["instance_id"]), str(data["category"]), str(data.get("room", "")),
                       np.asarray(data["bbox_min"]), np.asarray(data["bbox_max"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise SceneError(f"bad object entry {data!r}: {exc}") from exc


@dataclass(frozen=True)
class Room:
    """A rectangular room's interior (inner wall faces), with its name and function."""

    name: str
    kind: str
    x_min: float
    y_min: float
    x_max: float
    y_max: float

    def __post_init__(self) -> None:
        if not (self.x_max > self.x_min and self.y_max > self.y_min):
            raise SceneError(f"room {self.name} has an empty rectangle")

    @property
    def area_m2(self) -> float:
        return (self.x_max - self.x_min) * (self.y_max - self.y_min)

    @property
    def center(self) -> np.ndarray:
        return np.array([0.5 * (self.x_min + self.x_max), 0.5 * (self.y_min + self.y_max)])

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """Boolean mask of the (N,2) points inside the room's interior rectangle."""
        xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        return (xy[:, 0] >= self.x_min) & (xy[:, 0] < self.x_max) & (xy[:, 1] >= self.y_min) & (xy[:, 1] < self.y_max)

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "kind": self.kind,
                "rect": [float(self.x_min), float(self.y_min), float(self.x_max), float(self.y_max)]}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Room:
        try:
            x0, y0, x1, y1 = (float(v) for v in data["rect"])
            return cls(str(data["name"]), str(data.get("kind", "")), x0, y0, x1, y1)
        except (KeyError, TypeError, ValueError) as exc:
            raise SceneError(f"bad room entry {data!r}: {exc}") from exc


@dataclass(eq=False)
class Scene:
    """A complete simulated world (see module docstring). Arrays are validated and coerced."""

    name: str
    vertices: np.ndarray
    triangles: np.ndarray
    triangle_instance: np.ndarray
    triangle_class: np.ndarray
    objects: list[SceneObject]
    start_poses: np.ndarray
    gt_samples: dict[int, np.ndarray]
    size_class: str
    seed: int
    wall_height: float
    rooms: list[Room] = field(default_factory=list)
    _raycaster: Any = field(default=None, init=False, repr=False)
    _grids: dict[tuple[float, float, float], GroundTruthGrid] = field(default_factory=dict, init=False, repr=False)
    _normals: np.ndarray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self.vertices = np.ascontiguousarray(self.vertices, dtype=np.float32)
        self.triangles = np.ascontiguousarray(self.triangles, dtype=np.int32)
        self.triangle_instance = np.ascontiguousarray(self.triangle_instance, dtype=np.int32)
        self.triangle_class = np.ascontiguousarray(self.triangle_class, dtype=np.uint8)
        self.start_poses = np.ascontiguousarray(np.asarray(self.start_poses, dtype=np.float64).reshape(-1, 3))
        self.seed = int(self.seed)
        self.wall_height = float(self.wall_height)
        self.gt_samples = {int(k): np.ascontiguousarray(v, dtype=np.float32).reshape(-1, 3)
                           for k, v in self.gt_samples.items()}
        self._validate()

    def _validate(self) -> None:
        v, t = self.vertices, self.triangles
        if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0:
            raise SceneError(f"vertices must be (V,3), got {v.shape}")
        if t.ndim != 2 or t.shape[1] != 3 or len(t) == 0:
            raise SceneError(f"triangles must be (T,3), got {t.shape}")
        if t.min() < 0 or t.max() >= len(v):
            raise SceneError("triangle indices out of range")
        if not np.all(np.isfinite(v)):
            raise SceneError("vertices contain NaN/inf")
        if self.triangle_instance.shape != (len(t),) or self.triangle_class.shape != (len(t),):
            raise SceneError("triangle_instance / triangle_class must have one entry per triangle")
        if self.triangle_class.max() > CLASS_OBJECT:
            raise SceneError("triangle_class values must be 0..3")
        if self.size_class not in SIZE_CLASSES:
            raise SceneError(f"size_class must be one of {SIZE_CLASSES}, got {self.size_class!r}")
        ids = [o.instance_id for o in self.objects]
        if len(set(ids)) != len(ids):
            raise SceneError("duplicate object instance ids")
        present = set(np.unique(self.triangle_instance[self.triangle_instance > 0]).tolist())
        if present - set(ids):
            raise SceneError(f"triangles reference unknown instances {sorted(present - set(ids))[:5]}")
        if not np.isfinite(self.wall_height) or self.wall_height <= 0:
            raise SceneError("wall_height must be positive")

    # ------------------------------------------------------------------ geometry
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (min (3,), max (3,)) of the whole mesh, float64."""
        return self.vertices.min(axis=0).astype(np.float64), self.vertices.max(axis=0).astype(np.float64)

    def triangle_normals(self) -> np.ndarray:
        """Unit face normals (T,3) float32 from the winding (outward for generated scenes); cached."""
        if self._normals is None:
            tri = self.vertices[self.triangles].astype(np.float64)
            n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            norm = np.linalg.norm(n, axis=1, keepdims=True)
            self._normals = (n / np.maximum(norm, 1e-12)).astype(np.float32)
        return self._normals

    def floor_area_m2(self) -> float:
        """Interior floor area: upward floor-class faces at z ~ 0 (what size classes refer to).

        Generated scenes only tessellate the exposed floor (rooms and doorways, not the slab
        under walls), so this is the walkable-before-furniture area, also for user meshes.
        """
        from .sampling import triangle_areas

        tri_z = self.vertices[self.triangles][:, :, 2].mean(axis=1)
        mask = (self.triangle_class == CLASS_FLOOR) & (self.triangle_normals()[:, 2] > 0.9) & (np.abs(tri_z) < 0.05)
        return float(triangle_areas(self.vertices, self.triangles[mask]).sum())

    def raycasting_scene(self) -> open3d.t.geometry.RaycastingScene:
        """Open3D ray caster holding the whole mesh as geometry 0 (primitive id = triangle index); cached."""
        if self._raycaster is None:
            import open3d as o3d

            rc = o3d.t.geometry.RaycastingScene()
            rc.add_triangles(o3d.core.Tensor(self.vertices), o3d.core.Tensor(self.triangles.astype(np.uint32)))
            self._raycaster = rc
        return self._raycaster

    def instance_of_primitive(self, primitive_ids: np.ndarray) -> np.ndarray:
        """Map ray-cast primitive ids to instance ids (0 = structure); misses (0xFFFFFFFF) -> -1."""
        ids = np.asarray(primitive_ids).astype(np.int64, copy=False)
        valid = (ids >= 0) & (ids < len(self.triangles))
        out = np.full(ids.shape, -1, dtype=np.int32)
        out[valid] = self.triangle_instance[ids[valid]]
        return out

    def object(self, instance_id: int) -> SceneObject:
        """The object with this instance id (KeyError if absent)."""
        for obj in self.objects:
            if obj.instance_id == instance_id:
                return obj
        raise KeyError(f"no object with instance id {instance_id} in scene {self.name!r}")

    def categories(self) -> list[str]:
        """Sorted distinct object categories."""
        return sorted({o.category for o in self.objects})

    def ground_truth(
        self, resolution: float = 0.05, robot_height: float = 1.1, robot_radius: float = 0.3
    ) -> GroundTruthGrid:
        """Cached :func:`ground_truth.free_space_grid` for these parameters."""
        from .ground_truth import free_space_grid

        key = (float(resolution), float(robot_height), float(robot_radius))
        if key not in self._grids:
            self._grids[key] = free_space_grid(self, resolution, robot_height, robot_radius)
        return self._grids[key]

    # ------------------------------------------------------------------ persistence
    def save(self, directory: Path) -> None:
        """Write mesh.ply, labels.npz, scene.json and gt/<instance>.npy into `directory`."""
        directory = Path(directory)
        (directory / GT_DIR).mkdir(parents=True, exist_ok=True)
        write_ply(directory / MESH_FILE, self.vertices, self.triangles)
        np.savez_compressed(directory / LABELS_FILE, triangle_instance=self.triangle_instance,
                            triangle_class=self.triangle_class)
        meta = {
            "format_version": FORMAT_VERSION,
            "name": self.name,
            "size_class": self.size_class,
            "seed": self.seed,
            "wall_height": self.wall_height,
            "floor_area_m2": self.floor_area_m2(),
            "objects": [o.to_json() for o in self.objects],
            "rooms": [r.to_json() for r in self.rooms],
            "start_poses": self.start_poses.tolist(),
        }
        (directory / META_FILE).write_text(json.dumps(meta, indent=1))
        for stale in (directory / GT_DIR).glob("*.npy"):
            stale.unlink()
        for inst, pts in self.gt_samples.items():
            np.save(directory / GT_DIR / f"{inst}.npy", pts)

    @classmethod
    def load(cls, directory: Path) -> Scene:
        """Read a folder written by :meth:`save`; raises SceneError naming what is wrong."""
        directory = Path(directory)
        if not directory.is_dir():
            raise SceneError(f"scene folder {directory} does not exist")
        for name in (MESH_FILE, LABELS_FILE, META_FILE):
            if not (directory / name).is_file():
                raise SceneError(f"scene folder {directory} lacks {name}")
        try:
            meta = json.loads((directory / META_FILE).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise SceneError(f"{directory / META_FILE} is not valid JSON: {exc}") from exc
        if not isinstance(meta, dict) or meta.get("format_version") != FORMAT_VERSION:
            raise SceneError(f"{directory / META_FILE}: unsupported format_version "
                             f"{meta.get('format_version') if isinstance(meta, dict) else None!r}")
        try:
            vertices, triangles = read_mesh(directory / MESH_FILE)
        except Exception as exc:  # noqa: BLE001 - any reader failure is a bad folder
            raise SceneError(f"cannot read {directory / MESH_FILE}: {exc}") from exc
        try:
            with np.load(directory / LABELS_FILE) as labels:
                triangle_instance = labels["triangle_instance"]
                triangle_class = labels["triangle_class"]
        except Exception as exc:  # noqa: BLE001
            raise SceneError(f"cannot read {directory / LABELS_FILE}: {exc}") from exc
        try:
            objects = [SceneObject.from_json(o) for o in meta["objects"]]
            rooms = [Room.from_json(r) for r in meta.get("rooms", [])]
            gt: dict[int, np.ndarray] = {}
            for obj in objects:
                path = directory / GT_DIR / f"{obj.instance_id}.npy"
                if not path.is_file():
                    raise SceneError(f"missing ground-truth samples {path}")
                gt[obj.instance_id] = np.load(path)
            return cls(
                name=str(meta["name"]), vertices=vertices, triangles=triangles,
                triangle_instance=triangle_instance, triangle_class=triangle_class, objects=objects,
                start_poses=np.asarray(meta["start_poses"], dtype=np.float64).reshape(-1, 3),
                gt_samples=gt, size_class=str(meta["size_class"]), seed=int(meta["seed"]),
                wall_height=float(meta["wall_height"]), rooms=rooms,
            )
        except SceneError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise SceneError(f"{directory / META_FILE}: {type(exc).__name__}: {exc}") from exc

    @classmethod
    def from_mesh(
        cls,
        mesh_path: Path,
        labels_path: Path,
        *,
        name: str | None = None,
        seed: int = 0,
        samples_per_object: int = 10_000,
        num_start_poses: int = 8,
    ) -> Scene:
        """Build a scene from a user's mesh and labels JSON (format: see `mesh_import`)."""
        from .mesh_import import scene_from_mesh

        return scene_from_mesh(mesh_path, labels_path, name=name, seed=seed,
                               samples_per_object=samples_per_object, num_start_poses=num_start_poses)
