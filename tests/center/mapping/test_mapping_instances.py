"""ObjectMap tracks the two-room scene's table, chair and shelf across frames with stable ids."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest
from scipy.spatial import cKDTree

from center.mapping import (
    FrameView,
    GeometricSegmenter,
    GroundTruthSegmenter,
    ObjectMap,
    ObjectMapParams,
    backproject,
    grid_normals,
)
from protocol.messages import DepthFrame, Intrinsics, Pose2D
from sim_agents.params import HEAD_CAMERA, NoiseSpec
from sim_agents.scenes import two_room_scene
from sim_agents.sensors import depth_to_uint16_mm, render_depth

from .views import head_pose_towards as _look

SPEC = HEAD_CAMERA
CATS = {1: "table", 2: "chair", 3: "shelf"}
# (camera x, y, look-at target): around the table and chair in the west room, the shelf in the east room
VIEWS = [(0.8, 4.2, (2.0, 2.5, 0.5)), (3.4, 2.5, (2.0, 2.0, 0.5)), (0.7, 2.3, (2.0, 1.5, 0.4)),
         (3.2, 0.8, (2.0, 2.5, 0.4)), (2.0, 4.3, (2.0, 1.5, 0.4)), (1.0, 0.7, (2.0, 2.0, 0.4)),
         (3.3, 4.1, (2.0, 2.0, 0.4)), (0.6, 3.3, (2.0, 2.0, 0.4)), (6.0, 2.6, (6.0, 0.4, 0.8)),
         (5.0, 2.0, (6.0, 0.4, 0.8)), (7.0, 2.0, (6.0, 0.4, 0.8)), (6.0, 3.5, (6.0, 0.4, 0.8))]



@pytest.fixture(scope="module")
def scene():
    return two_room_scene(samples_per_object=500)


@pytest.fixture(scope="module")
def frames(scene) -> list[DepthFrame]:
    rc, rng = scene.raycasting_scene(), np.random.default_rng(0)
    fx, fy, cx, cy = SPEC.intrinsics()
    out = []
    for seq, (x, y, target) in enumerate(VIEWS):
        pose, theta = _look(x, y, target)
        r = render_depth(rc, scene.triangle_instance, SPEC, pose, rng=rng, noise=NoiseSpec())
        present = [int(i) for i in np.unique(r.instance) if i >= 1]
        out.append(DepthFrame(
            mission_id="m1", robot_id="r1", seq=seq, sim_time=float(seq), sensor="head",
            pose=Pose2D(x=x, y=y, theta=theta), camera_pose=pose.tolist(),
            intrinsics=Intrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=SPEC.width, height=SPEC.height),
            depth=depth_to_uint16_mm(r.depth_m), instance=r.instance, max_range=SPEC.max_range_m,
            min_range=SPEC.min_range_m, instance_categories={i: CATS[i] for i in present}))
    return out


def _dominant(om: ObjectMap, seg_map: dict[int, int], gt_frame_ids: np.ndarray, labels: np.ndarray) -> dict:
    """GT id -> the global id most of its pixels went to in this frame."""
    out = {}
    for g in (1, 2, 3):
        sel = (gt_frame_ids == g) & (labels >= 0)
        if sel.sum() < 50:
            continue
        ids, cnt = np.unique([seg_map[int(s)] for s in labels[sel]], return_counts=True)
        out[g] = int(ids[np.argmax(cnt)])
    return out


def test_ground_truth_segments_track_the_objects(scene, frames, tmp_path) -> None:
    om = ObjectMap()
    for f in frames:
        om.integrate_frame(f, GroundTruthSegmenter())
    assert om.frames == len(frames) >= 10
    objs = {o.instance_id: o for o in om.objects()}
    assert set(objs) == {1, 2, 3}
    for g, o in objs.items():
        assert o.category == CATS[g]
        assert o.observations >= 4
        pts = om.points(g)
        d = scene.raycasting_scene().compute_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy()
        assert np.quantile(d, 0.95) < 0.03, g
        comp = np.mean(cKDTree(pts).query(scene.gt_samples[g])[0] < 0.05)
        assert comp > 0.5, (g, comp)
        n = om.normals(g)
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-9)
    assert objs[3].last_seen == max(f.sim_time for f in frames if 3 in (f.instance_categories or {}))
    # the table top's normals point up (towards the cameras above it)
    top = om.points(1)[:, 2] > 0.74
    assert np.median(om.normals(1)[top, 2]) > 0.9
    om.save_ply(2, tmp_path / "chair.ply")
    assert (tmp_path / "chair.ply").stat().st_size > 100
    assert len(om.to_point_cloud(3).points) == len(om.points(3))


def test_geometric_segments_get_stable_ids(scene, frames) -> None:
    om, seg = ObjectMap(ObjectMapParams(stride=2)), GeometricSegmenter()
    per_frame = []
    for f in frames:
        s = 2
        pts = backproject(f.depth.astype(np.float64) * f.depth_unit,
                          (f.intrinsics.fx, f.intrinsics.fy, f.intrinsics.cx, f.intrinsics.cy),
                          np.asarray(f.camera_pose), s)
        view = FrameView.from_frame(f, s)
        segmentation = seg.segment(pts, view)
        mapping = om.integrate(view, pts, segmentation)
        per_frame.append(_dominant(om, mapping, view.instance, segmentation.labels))
    finals = {}
    for g in (1, 2, 3):
        ids = [om.resolve(d[g]) for d in per_frame if g in d]  # ids handed out, after later merges
        assert len(ids) >= 4, g
        values, counts = np.unique(ids, return_counts=True)
        assert counts.max() >= 0.6 * len(ids), (g, ids)  # see the report: fragments may persist
        finals[g] = int(values[np.argmax(counts)])
    assert len(set(finals.values())) == 3  # three distinct objects
    om.prune(seg.is_structure)
    reported = {o.instance_id for o in om.objects()}
    assert set(finals.values()) <= reported


def test_normals_of_a_plane_face_the_camera() -> None:
    u, v = np.meshgrid(np.linspace(-0.5, 0.5, 20), np.linspace(-0.5, 0.5, 15))
    pts = np.stack([u, v, np.full_like(u, 2.0)], axis=-1)
    pts[7, 7] = np.nan
    n = grid_normals(pts, np.zeros(3))
    inner = n[1:-1, 1:-1].reshape(-1, 3)
    ok = np.isfinite(inner[:, 0])
    assert ok.sum() >= inner.shape[0] - 5
    np.testing.assert_allclose(inner[ok], np.tile([0, 0, -1.0], (ok.sum(), 1)), atol=1e-9)
    assert np.all(np.isnan(n[0]))
    sel = np.array([5 * 20 + 5, 3 * 20 + 10, 0, 7 * 20 + 7])
    np.testing.assert_allclose(grid_normals(pts, np.zeros(3), index=sel), n.reshape(-1, 3)[sel], equal_nan=True)


def test_params_validate() -> None:
    with pytest.raises(ValueError):
        ObjectMapParams(overlap_threshold=0.0)
    with pytest.raises(ValueError):
        ObjectMapParams(stride=0)
