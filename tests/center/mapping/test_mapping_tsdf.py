"""TSDF fusion of rendered frames of the two-room scene, and the per-voxel label store."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest

from center.mapping import TSDFMap, TSDFParams, VoxelVotes
from center.mapping.tsdf import unpack_voxel_keys
from sim_agents.params import HEAD_CAMERA
from sim_agents.scenes import two_room_scene
from sim_agents.sensors import render_depth

from .views import head_view as _look

SPEC = HEAD_CAMERA  # 320 x 240



@pytest.fixture(scope="module")
def scene():
    return two_room_scene(samples_per_object=500)


@pytest.fixture(scope="module")
def renders(scene):
    poses = [_look(0.8, 4.2, (2.0, 2.5, 0.5)), _look(3.4, 2.5, (2.0, 2.0, 0.5)), _look(0.7, 2.3, (2.0, 1.5, 0.4)),
             _look(3.2, 0.8, (2.0, 2.5, 0.4)), _look(2.0, 4.3, (2.0, 1.5, 0.4)), _look(6.0, 2.6, (6.0, 0.4, 0.8)),
             _look(5.0, 2.0, (6.0, 0.4, 0.8))]
    rc = scene.raycasting_scene()
    return [render_depth(rc, scene.triangle_instance, SPEC, t) for t in poses]


@pytest.fixture(scope="module")
def fused(renders):
    tsdf = TSDFMap(TSDFParams(block_count=20_000))
    for r in renders:
        tsdf.integrate(r.depth_m, SPEC.intrinsics(), r.world_from_camera, 5.0, labels=r.instance)
    return tsdf


def test_mesh_lies_on_the_scene_surface(scene, fused) -> None:
    mesh = fused.extract_mesh()
    v = np.asarray(mesh.vertices)
    assert fused.frames == 7 and len(v) > 10_000 and len(mesh.triangles) > 10_000
    d = scene.raycasting_scene().compute_distance(o3d.core.Tensor(v.astype(np.float32))).numpy()
    vs = fused.params.voxel_size
    assert np.median(d) < 0.5 * vs
    assert np.quantile(d, 0.99) < 2.0 * vs
    pts = fused.extract_points()
    dp = scene.raycasting_scene().compute_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy()
    assert len(pts) > 10_000 and np.quantile(dp, 0.99) < 2.0 * vs


def test_mesh_covers_the_objects(scene, fused) -> None:
    surf = np.asarray(fused.extract_mesh().vertices)
    from scipy.spatial import cKDTree

    tree = cKDTree(surf)
    for inst in (1, 2, 3):
        d, _ = tree.query(scene.gt_samples[inst])
        assert np.mean(d < 0.05) > 0.4, inst


def test_labels_follow_the_instances(scene, fused) -> None:
    for inst in (1, 2, 3):
        pts = fused.points_of(inst)
        assert len(pts) > 100
        d = scene.raycasting_scene().compute_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy()
        assert np.quantile(d, 0.95) < fused.params.voxel_size
        lab = fused.labels_at(scene.gt_samples[inst])
        seen = lab >= 0
        assert seen.mean() > 0.15 and np.mean(lab[seen] == inst) > 0.8
    assert fused.labels_at(np.array([[50.0, 50.0, 50.0], [np.nan, 0.0, 0.0]])).tolist() == [-1, -1]


def test_mask_drops_pixels_and_empty_frames_count(renders, tmp_path) -> None:
    r = renders[0]
    tsdf = TSDFMap(TSDFParams(block_count=2000))
    tsdf.integrate(r.depth_m, SPEC.intrinsics(), r.world_from_camera, 5.0, mask=np.ones(r.depth_m.shape, bool))
    assert tsdf.frames == 1 and tsdf.block_count == 0 and len(tsdf.extract_points()) == 0
    assert len(tsdf.extract_mesh().vertices) == 0
    table = r.instance == 1
    tsdf.integrate(r.depth_m, SPEC.intrinsics(), r.world_from_camera, 5.0, mask=table)
    pts = tsdf.extract_points()
    assert len(pts) > 1000
    near_table = (np.abs(pts[:, 0] - 2.0) < 0.55) & (np.abs(pts[:, 1] - 2.5) < 0.35) & (pts[:, 2] > 0.72)
    assert not np.any(near_table)
    tsdf.save_mesh(tmp_path / "m.ply")
    assert (tmp_path / "m.ply").stat().st_size > 1000
    with pytest.raises(ValueError):
        tsdf.integrate(r.depth_m, SPEC.intrinsics(), r.world_from_camera, 5.0, mask=np.ones((2, 2), bool))


def test_depth_max_limits_integration(renders) -> None:
    r = renders[0]
    near = TSDFMap(TSDFParams(block_count=2000))
    near.integrate(r.depth_m, SPEC.intrinsics(), r.world_from_camera, 1.5)
    cam = r.world_from_camera[:3, 3]
    pts = near.extract_points()
    z = (pts - cam) @ r.world_from_camera[:3, 2]
    assert len(pts) == 0 or z.max() < 1.5 + 0.1


def test_voxel_votes_majority_is_exact_and_incremental() -> None:
    v = VoxelVotes(0.1)
    p = np.array([[0.05, 0.05, 0.05]])
    v.add(np.repeat(p, 3, axis=0), [2, 2, 2])
    v.add(p, [5])
    assert v.labels_at(p).tolist() == [2]
    v.add(np.repeat(p, 3, axis=0), [5, 5, 5])  # 5 now has 4 votes against 3
    assert v.labels_at(p).tolist() == [5]
    v.add(np.array([[1.05, 0.05, 0.05], [np.nan, 0, 0], [2.0, 2.0, 2.0]]), [7, 7, -1])
    assert v.labels().tolist() == [5, 7] and len(v) == 2
    np.testing.assert_allclose(v.points_of(7), [[1.05, 0.05, 0.05]])
    v.remove_label(5)
    assert v.labels_at(p).tolist() == [2]
    with pytest.raises(ValueError):
        v.add(p, [1 << 20])


def test_voxel_votes_match_a_brute_force_count() -> None:
    rng = np.random.default_rng(3)
    v = VoxelVotes(0.5)
    allp, alll = [], []
    for _ in range(6):
        pts = rng.uniform(0, 2, size=(400, 3))
        lab = rng.integers(0, 4, size=400)
        v.add(pts, lab)
        allp.append(pts)
        alll.append(lab)
    pts, lab = np.vstack(allp), np.concatenate(alll)
    cell = np.floor(pts / 0.5).astype(int)
    keys = cell[:, 0] * 100 + cell[:, 1] * 10 + cell[:, 2]
    for k in np.unique(keys)[:20]:
        counts = np.bincount(lab[keys == k], minlength=4)
        got = v.labels_at(pts[keys == k][:1])[0]
        assert counts[got] == counts.max()


def test_voxel_votes_sum_each_voxels_attributes_whatever_order_voxels_arrive() -> None:
    """The attributes live in first-vote order behind an index (new voxels append a row, the buffer grows): every
    voxel's sums match a brute-force count, in key order and row by row."""
    rng = np.random.default_rng(5)
    v = VoxelVotes(0.25, channels=2)
    sums: dict[tuple[int, int, int], np.ndarray] = {}
    for step in range(40):  # a window moving along x: old voxels seen again, new ones appended
        pts = rng.uniform((0.1 * step, 0, 0), (0.1 * step + 1.0, 1.0, 0.5), size=(300, 3))
        vals = rng.normal(size=(300, 2))
        v.add(pts, rng.integers(0, 3, size=300), vals)
        for c, val in zip(map(tuple, np.floor(pts / 0.25).astype(int)), vals, strict=True):
            sums[c] = sums.get(c, 0.0) + val
    assert len(v) == len(sums) and v._stored == len(sums) and len(v._store) >= len(sums)
    cells = np.floor(unpack_voxel_keys(v.keys, 0.25) / 0.25).astype(int)
    expected = np.array([sums[tuple(c)] for c in cells])
    np.testing.assert_allclose(v.values, expected, rtol=1e-12, atol=1e-12)
    rows = np.array([0, len(v) // 2, len(v) - 1])
    np.testing.assert_array_equal(v.values_at(rows), v.values[rows])
    with pytest.raises(ValueError, match="values"):
        v.add(pts, np.zeros(len(pts), dtype=np.int64))  # a store with attributes needs them


def test_params_validate() -> None:
    with pytest.raises(ValueError):
        TSDFParams(voxel_size=0.0)
    with pytest.raises(ValueError):
        TSDFParams(sdf_trunc=0.01)
    with pytest.raises(ValueError):
        TSDFParams(block_count=1.5)  # type: ignore[arg-type]
    assert TSDFParams().depth_max("hand") == 1.5 and TSDFParams().depth_max("head") == 5.0
    with pytest.raises(ValueError):
        TSDFParams().depth_max("tail")


def test_the_block_map_grows_in_small_steps_and_fuses_the_same(renders, fused) -> None:
    small = TSDFMap(TSDFParams(block_count=200, block_growth=0.25))
    for r in renders:
        small.integrate(r.depth_m, SPEC.intrinsics(), r.world_from_camera, 5.0, labels=r.instance)
    h = small._grid.hashmap()
    assert small.block_count == fused.block_count  # the same blocks as one big pre-allocation
    assert h.capacity() <= 1.25 * h.size() + 64 + max(r.depth_m.size for r in renders)  # no doubling
    a, b = np.sort(small.extract_points(), axis=0), np.sort(fused.extract_points(), axis=0)
    assert a.shape == b.shape and np.allclose(a, b)
    with pytest.raises(ValueError):
        TSDFParams(block_growth=0.0)
