from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest

from sim_agents.scenes import (
    CLASS_CEILING,
    CLASS_FLOOR,
    CLASS_OBJECT,
    CLASS_WALL,
    INVALID_PRIMITIVE,
    Scene,
    SceneError,
    SceneObject,
)
from sim_agents.scenes.fixtures import TWO_ROOM_SHELF_BOARDS
from sim_agents.scenes.furniture import shelf_board_levels
from sim_agents.scenes.mesh_io import write_ply
from sim_agents.scenes.primitives import MeshBuilder, box, rect_face


def _cast(scene: Scene, rays: list[list[float]]) -> dict[str, np.ndarray]:
    out = scene.raycasting_scene().cast_rays(o3d.core.Tensor(np.asarray(rays, dtype=np.float32)))
    return {k: v.numpy() for k, v in out.items()}


def test_fixture_layout(two_rooms: Scene) -> None:
    assert [o.category for o in two_rooms.objects] == ["table", "chair", "shelf"]
    assert two_rooms.floor_area_m2() == pytest.approx(2 * 3.74 * 4.6 + 0.12, abs=1e-3)
    assert two_rooms.start_poses.shape == (8, 3)
    lo, hi = two_rooms.bounds()
    np.testing.assert_allclose(lo, [0, 0, -0.1], atol=1e-6)
    np.testing.assert_allclose(hi, [8, 5, 2.7], atol=1e-6)
    assert two_rooms.object(3).category == "shelf"
    with pytest.raises(KeyError):
        two_rooms.object(99)


def test_raycasting_primitive_ids_index_triangles(two_rooms: Scene) -> None:
    assert two_rooms.raycasting_scene() is two_rooms.raycasting_scene()
    hit = _cast(two_rooms, [[2.0, 2.5, 2.0, 0, 0, -1], [1.0, 1.0, 2.0, 0, 0, -1], [1.0, 1.0, 1.0, 0, 0, 1],
                            [1.0, 1.0, 1.0, -1, 0, 0], [1.0, 1.0, 5.0, 0, 0, 1]])
    inst = two_rooms.instance_of_primitive(hit["primitive_ids"])
    np.testing.assert_array_equal(inst, [1, 0, 0, 0, -1])
    cls = two_rooms.triangle_class[hit["primitive_ids"][:4].astype(np.int64)]
    np.testing.assert_array_equal(cls, [CLASS_OBJECT, CLASS_FLOOR, CLASS_CEILING, CLASS_WALL])
    assert hit["t_hit"][0] == pytest.approx(2.0 - 0.752, abs=1e-4)


def test_instance_of_primitive_vectorised(two_rooms: Scene) -> None:
    ids = np.array([[0, INVALID_PRIMITIVE], [len(two_rooms.triangles) - 1, 10**9]], dtype=np.uint32)
    out = two_rooms.instance_of_primitive(ids)
    assert out.shape == (2, 2)
    assert out[0, 1] == -1 and out[1, 1] == -1
    assert out[1, 0] == two_rooms.triangle_instance[-1]


def test_shelf_compartments_are_concave(two_rooms: Scene) -> None:
    shelf = two_rooms.object(3)
    levels = shelf_board_levels(1.6, TWO_ROOM_SHELF_BOARDS) + 0.002
    mids = 0.5 * (levels[:-1] + levels[1:])
    xs = np.linspace(shelf.bbox_min[0] + 0.1, shelf.bbox_max[0] - 0.1, 5)
    rays = [[x, 1.5, z, 0, -1, 0] for z in mids for x in xs]
    hit = _cast(two_rooms, rays)
    assert np.all(two_rooms.instance_of_primitive(hit["primitive_ids"]) == 3)
    hit_y = 1.5 - hit["t_hit"]
    back_face = shelf.bbox_min[1] + 0.015
    np.testing.assert_allclose(hit_y, back_face, atol=1e-3)  # the back panel, not the front
    assert shelf.bbox_max[1] - hit_y.max() > 0.3


def test_save_load_round_trip(tmp_path: Path, medium_scene: Scene) -> None:
    medium_scene.save(tmp_path / "s")
    assert {p.name for p in (tmp_path / "s").iterdir()} == {"mesh.ply", "labels.npz", "scene.json", "gt"}
    loaded = Scene.load(tmp_path / "s")
    for name in ("vertices", "triangles", "triangle_instance", "triangle_class", "start_poses"):
        a, b = getattr(medium_scene, name), getattr(loaded, name)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
    assert [o.to_json() for o in loaded.objects] == [o.to_json() for o in medium_scene.objects]
    assert loaded.rooms == medium_scene.rooms
    assert all(np.array_equal(loaded.gt_samples[k], v) for k, v in medium_scene.gt_samples.items())
    assert (loaded.name, loaded.size_class, loaded.seed, loaded.wall_height) == (
        medium_scene.name, medium_scene.size_class, medium_scene.seed, medium_scene.wall_height)
    mesh = o3d.io.read_triangle_mesh(str(tmp_path / "s" / "mesh.ply"))
    assert len(mesh.triangles) == len(medium_scene.triangles)


@pytest.mark.parametrize("breakage", ["missing_dir", "no_mesh", "bad_json", "bad_version", "short_labels", "no_gt"])
def test_load_bad_folder_raises_scene_error(tmp_path: Path, two_rooms: Scene, breakage: str) -> None:
    folder = tmp_path / "scene"
    two_rooms.save(folder)
    if breakage == "missing_dir":
        shutil.rmtree(folder)
    elif breakage == "no_mesh":
        (folder / "mesh.ply").unlink()
    elif breakage == "bad_json":
        (folder / "scene.json").write_text("{not json")
    elif breakage == "bad_version":
        meta = json.loads((folder / "scene.json").read_text())
        meta["format_version"] = 99
        (folder / "scene.json").write_text(json.dumps(meta))
    elif breakage == "short_labels":
        np.savez(folder / "labels.npz", triangle_instance=np.zeros(3, np.int32), triangle_class=np.zeros(3, np.uint8))
    elif breakage == "no_gt":
        (folder / "gt" / "2.npy").unlink()
    with pytest.raises(SceneError):
        Scene.load(folder)


def test_scene_object_validation() -> None:
    with pytest.raises(SceneError):
        SceneObject(0, "chair", "", np.zeros(3), np.ones(3))
    with pytest.raises(SceneError):
        SceneObject(1, "chair", "", np.ones(3), np.zeros(3))


def _hand_made_room(folder: Path, inline: bool, with_poses: bool, suffix: str = ".ply") -> tuple[Path, Path]:
    """A 6 m x 4 m room with 0.1 m walls, a crate (id 1) and a pole (id 2)."""
    b = MeshBuilder()
    b.add(rect_face(0, 0, 6, 4, 0.0, up=True), 0, 0)
    b.add(rect_face(0, 0, 6, 4, 2.5, up=False), 0, 0)
    for lo, hi in [((-0.1, -0.1, 0), (6.1, 0, 2.5)), ((-0.1, 4, 0), (6.1, 4.1, 2.5)),
                   ((-0.1, 0, 0), (0, 4, 2.5)), ((6, 0, 0), (6.1, 4, 2.5))]:
        b.add(box(lo, hi), 0, 0)
    b.add(box((4.5, 2.5, 0.001), (5.5, 3.5, 0.8)), 1, 0)
    b.add(box((1.0, 3.0, 0.001), (1.2, 3.2, 2.0)), 2, 0)
    vertices, triangles, inst, _ = b.build()
    vertices = vertices + np.float32([10.0, -3.0, 5.0])  # arbitrary offset: from_mesh puts the floor at z = 0
    if suffix == ".ply":
        mesh_path = folder / "room.ply"
        write_ply(mesh_path, vertices, triangles)
    else:
        import trimesh

        mesh_path = folder / "room.obj"
        trimesh.Trimesh(vertices, triangles, process=False).export(mesh_path)
    labels = {"objects": [{"instance": 1, "category": "cabinet", "room": "hall"}, {"instance": 2, "category": "pole"}]}
    if inline:
        labels["triangle_instance"] = inst.tolist()
    else:
        np.save(folder / "faces.npy", inst)
        labels["triangle_instance"] = "faces.npy"
    if with_poses:
        labels["start_poses"] = [[2.0 + 10, 1.0 - 3, 0.0]]
    (folder / "labels.json").write_text(json.dumps(labels))
    return mesh_path, folder / "labels.json"


@pytest.mark.parametrize("inline,suffix", [(False, ".ply"), (True, ".obj")])
def test_from_mesh(tmp_path: Path, inline: bool, suffix: str) -> None:
    mesh_path, labels_path = _hand_made_room(tmp_path, inline=inline, with_poses=False, suffix=suffix)
    scene = Scene.from_mesh(mesh_path, labels_path, samples_per_object=500)
    assert scene.size_class == "custom"
    assert scene.vertices[:, 2].min() == pytest.approx(0.0)
    assert scene.floor_area_m2() == pytest.approx(24.0, abs=1e-3)
    assert scene.wall_height == pytest.approx(2.5)
    assert [o.category for o in scene.objects] == ["cabinet", "pole"]
    assert scene.object(1).room == "hall"
    np.testing.assert_allclose(scene.object(1).bbox_min, [14.5, -0.5, 0.001], atol=1e-5)
    counts = np.bincount(scene.triangle_class, minlength=4)
    assert counts[CLASS_FLOOR] == 2 + 4 * 0 and counts[CLASS_CEILING] >= 2 and counts[CLASS_OBJECT] == 24
    assert counts[CLASS_WALL] > 0
    assert scene.start_poses.shape == (8, 3)
    grid = scene.ground_truth()
    assert grid.is_collision_free(scene.start_poses[:, :2]).all()
    assert grid.is_reachable(scene.start_poses[:, :2]).all()
    d = np.linalg.norm(scene.start_poses[:, None, :2] - scene.start_poses[None, :, :2], axis=2)
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 0.75
    rc = scene.raycasting_scene()
    for inst, pts in scene.gt_samples.items():
        assert len(pts) == 500
        assert rc.compute_distance(o3d.core.Tensor(pts)).numpy().max() < 1e-3
        assert np.all(pts >= scene.object(inst).bbox_min - 1e-4)


def test_from_mesh_keeps_given_poses_and_rejects_bad_labels(tmp_path: Path) -> None:
    mesh_path, labels_path = _hand_made_room(tmp_path, inline=True, with_poses=True)
    scene = Scene.from_mesh(mesh_path, labels_path, samples_per_object=50)
    np.testing.assert_allclose(scene.start_poses, [[12.0, -2.0, 0.0]])
    labels = json.loads(labels_path.read_text())
    labels["triangle_instance"] = labels["triangle_instance"][:-1]
    labels_path.write_text(json.dumps(labels))
    with pytest.raises(SceneError):
        Scene.from_mesh(mesh_path, labels_path)
    labels_path.write_text(json.dumps({"objects": []}))
    with pytest.raises(SceneError):
        Scene.from_mesh(mesh_path, labels_path)
    with pytest.raises(SceneError):
        Scene.from_mesh(tmp_path / "nope.ply", labels_path)
