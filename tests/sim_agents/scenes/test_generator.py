from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest

from sim_agents.scenes import (
    CATEGORIES,
    CLASS_OBJECT,
    SIZE_CLASSES,
    GeneratorParams,
    Scene,
    SceneError,
    generate_scene,
)


def _cast(scene: Scene, rays: np.ndarray) -> dict[str, np.ndarray]:
    out = scene.raycasting_scene().cast_rays(o3d.core.Tensor(rays.astype(np.float32)))
    return {k: v.numpy() for k, v in out.items()}


def test_same_seed_is_byte_identical() -> None:
    a = generate_scene("small", seed=7)
    b = generate_scene("small", seed=7)
    for name in ("vertices", "triangles", "triangle_instance", "triangle_class", "start_poses"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    assert a.gt_samples.keys() == b.gt_samples.keys()
    assert all(a.gt_samples[k].tobytes() == b.gt_samples[k].tobytes() for k in a.gt_samples)
    assert [o.to_json() for o in a.objects] == [o.to_json() for o in b.objects]


def test_different_seeds_differ(small_scene: Scene) -> None:
    other = generate_scene("small", seed=2)
    assert small_scene.vertices.shape != other.vertices.shape or not np.array_equal(small_scene.vertices, other.vertices)
    assert small_scene.floor_area_m2() != pytest.approx(other.floor_area_m2())


@pytest.mark.parametrize("size", ["small", "medium", "large", "xlarge"])
@pytest.mark.parametrize("seed", [3, 11])
def test_area_and_rooms_in_size_class(size: str, seed: int) -> None:
    scene = generate_scene(size, seed=seed)
    area = scene.floor_area_m2()
    cls = SIZE_CLASSES[size]
    assert cls.area_min <= area < cls.area_max
    assert cls.rooms[0] <= len(scene.rooms) <= cls.rooms[1]
    assert scene.size_class == size
    assert sum(r.area_m2 for r in scene.rooms) == pytest.approx(area, rel=0.02)


def test_size_class_bounds() -> None:
    assert generate_scene("small", seed=5).floor_area_m2() < 230
    assert generate_scene("large", seed=5).floor_area_m2() > 300


def test_medium_scene_objects(medium_scene: Scene) -> None:
    cats = {o.category for o in medium_scene.objects}
    assert len(cats) >= 8 and cats <= set(CATEGORIES)
    assert 25 <= len(medium_scene.objects) <= 60
    ids = [o.instance_id for o in medium_scene.objects]
    assert len(set(ids)) == len(ids) and min(ids) >= 1
    room_names = {r.name for r in medium_scene.rooms}
    for obj in medium_scene.objects:
        tris = medium_scene.triangle_instance == obj.instance_id
        assert tris.any()
        assert np.all(medium_scene.triangle_class[tris] == CLASS_OBJECT)
        assert obj.room in room_names
        pts = medium_scene.vertices[medium_scene.triangles[tris].ravel()]
        np.testing.assert_allclose(pts.min(axis=0), obj.bbox_min, atol=1e-5)
        np.testing.assert_allclose(pts.max(axis=0), obj.bbox_max, atol=1e-5)
    assert np.all(medium_scene.triangle_class[medium_scene.triangle_instance == 0] != CLASS_OBJECT)


def test_objects_do_not_overlap(medium_scene: Scene) -> None:
    lo = np.array([o.bbox_min[:2] for o in medium_scene.objects])
    hi = np.array([o.bbox_max[:2] for o in medium_scene.objects])
    overlap = np.clip(np.minimum(hi[:, None], hi[None]) - np.maximum(lo[:, None], lo[None]), 0, None).prod(axis=2)
    np.fill_diagonal(overlap, 0.0)
    assert overlap.max() == 0.0


def test_gt_samples_lie_on_their_object(medium_scene: Scene) -> None:
    rc = medium_scene.raycasting_scene()
    for obj in medium_scene.objects[::3]:
        pts = medium_scene.gt_samples[obj.instance_id]
        assert len(pts) >= 1000
        assert np.all(pts >= obj.bbox_min - 1e-4) and np.all(pts <= obj.bbox_max + 1e-4)
        dist = rc.compute_distance(o3d.core.Tensor(pts)).numpy()
        assert dist.max() < 1e-3
        closest = rc.compute_closest_points(o3d.core.Tensor(pts))["primitive_ids"].numpy()
        assert np.mean(medium_scene.instance_of_primitive(closest) == obj.instance_id) > 0.99


def test_walls_have_thickness(medium_scene: Scene) -> None:
    angles = np.arange(4) * np.pi / 2
    origins = np.repeat(medium_scene.start_poses[:, :2], 4, axis=0)
    dirs = np.tile(np.column_stack([np.cos(angles), np.sin(angles)]), (len(medium_scene.start_poses), 1))
    rays = np.column_stack([origins, np.full(len(origins), 0.5), dirs, np.zeros(len(origins))])
    first = _cast(medium_scene, rays)
    ok = np.isfinite(first["t_hit"]) & (medium_scene.instance_of_primitive(first["primitive_ids"]) == 0)
    assert ok.sum() >= 8
    entry = rays[ok, :3] + rays[ok, 3:] * (first["t_hit"][ok, None] + 1e-3)
    second = _cast(medium_scene, np.column_stack([entry, rays[ok, 3:]]))
    thickness = second["t_hit"] + 1e-3
    assert np.all(thickness >= 0.1)
    assert 0.1 <= np.median(thickness) <= 0.21


@pytest.mark.parametrize("size,seed", [("medium", 0), ("small", 1)])
def test_exterior_is_sealed(size: str, seed: int) -> None:
    scene = generate_scene(size, seed=seed)
    grid = scene.ground_truth()
    rng = np.random.default_rng(0)
    cells = np.argwhere(grid.reachable)
    pts = grid.cell_to_world(cells[rng.choice(len(cells), 300, replace=False)])
    angles = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    lo, hi = scene.bounds()
    for z in (0.5, 1.0, 2.3):
        o = np.repeat(pts, len(angles), axis=0)
        d = np.tile(np.column_stack([np.cos(angles), np.sin(angles)]), (len(pts), 1))
        rays = np.column_stack([o, np.full(len(o), z), d, np.zeros(len(o))])
        hit = _cast(scene, rays)
        assert np.all(np.isfinite(hit["t_hit"])), f"ray escaped at z={z}"
        p = rays[:, :3] + rays[:, 3:] * hit["t_hit"][:, None]
        assert np.all(p >= lo - 1e-3) and np.all(p <= hi + 1e-3)
    up = _cast(scene, np.column_stack([pts, np.full(len(pts), 1.0), np.zeros((len(pts), 2)), np.ones(len(pts))]))
    assert np.all(np.isfinite(up["t_hit"]))


def test_free_space_connected_and_rooms_reachable(medium_scene: Scene) -> None:
    from scipy import ndimage

    grid = medium_scene.ground_truth()
    labels, count = ndimage.label(grid.reachable)
    assert count == 1
    for room in medium_scene.rooms:
        iy, ix = np.nonzero(grid.reachable)
        xy = grid.cell_to_world(np.column_stack([iy, ix]))
        assert room.contains(xy).sum() * grid.resolution**2 > 1.0, room.name
    unreachable, _ = ndimage.label(grid.robot_free & ~grid.reachable)
    sizes = np.bincount(unreachable.ravel())[1:]
    assert sizes.size == 0 or sizes.max() * grid.resolution**2 < 0.3


def test_start_poses(medium_scene: Scene) -> None:
    poses = medium_scene.start_poses
    assert poses.shape[0] >= 8 and poses.shape[1] == 3
    grid = medium_scene.ground_truth()
    assert grid.is_collision_free(poses[:, :2]).all()
    assert grid.is_reachable(poses[:, :2]).all()
    d = np.linalg.norm(poses[:, None, :2] - poses[None, :, :2], axis=2)
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 0.75
    assert np.linalg.norm(poses[:, :2] - poses[0, :2], axis=1).max() < 4.0
    rooms = {next(r.name for r in medium_scene.rooms if r.contains(p[None])[0]) for p in poses[:, :2]}
    assert len(rooms) == 1


def test_bad_arguments() -> None:
    with pytest.raises(SceneError):
        generate_scene("huge", seed=0)
    with pytest.raises(ValueError):
        GeneratorParams(door_width=(0.5, 0.7))
    with pytest.raises(ValueError):
        GeneratorParams(loop_probability=1.5)
    with pytest.raises(ValueError):
        GeneratorParams(wall_height=1.0)


def test_params_change_output() -> None:
    sparse = generate_scene("small", seed=4, params=GeneratorParams(furniture_density=0.0, samples_per_object=100))
    dense = generate_scene("small", seed=4, params=GeneratorParams(furniture_density=1.5, samples_per_object=100))
    assert len(sparse.objects) < len(dense.objects)
    assert all(len(v) == 100 for v in sparse.gt_samples.values())
