"""Other robots' bodies are masked out of depth frames (a cylinder placed in a synthetic scene)."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest

from center.mapping import TSDFMap, TSDFParams, body_mask
from center.mapping.body_mask import _in_view
from sim_agents.params import HEAD_CAMERA
from sim_agents.sensors import look_pose, render_depth

SPEC = HEAD_CAMERA


def _scene_with_robot(center=(2.0, 0.3), radius=0.3, height=1.1):
    floor = o3d.geometry.TriangleMesh.create_box(8.0, 8.0, 0.01).translate((-2.0, -4.0, -0.01))
    wall = o3d.geometry.TriangleMesh.create_box(0.1, 8.0, 2.5).translate((4.0, -4.0, 0.0))
    robot = o3d.geometry.TriangleMesh.create_cylinder(radius=radius, height=height, resolution=48)
    robot.translate((center[0], center[1], height / 2.0))
    parts = [floor, wall, robot]
    verts, tris, inst, off = [], [], [], 0
    for i, m in enumerate(parts):
        v, t = np.asarray(m.vertices), np.asarray(m.triangles)
        verts.append(v)
        tris.append(t + off)
        inst.append(np.full(len(t), 1 if i == 2 else 0, dtype=np.int32))
        off += len(v)
    rc = o3d.t.geometry.RaycastingScene()
    rc.add_triangles(o3d.core.Tensor(np.vstack(verts).astype(np.float32)),
                     o3d.core.Tensor(np.vstack(tris).astype(np.uint32)))
    return rc, np.concatenate(inst)


@pytest.fixture(scope="module")
def frame():
    rc, inst = _scene_with_robot()
    pose = look_pose(np.array([0.0, 0.0, 1.05]), 0.0, -0.3)
    return render_depth(rc, inst, SPEC, pose)


def test_mask_is_the_cylinder(frame) -> None:
    robot_px = frame.instance == 1
    assert robot_px.sum() > 2000
    m = body_mask(frame.depth_m, SPEC.intrinsics(), frame.world_from_camera, np.array([[2.0, 0.3, 0.3]]),
                  height=1.2, margin=0.02)
    assert m[robot_px].mean() > 0.99
    assert m[frame.instance == 0].mean() < 0.01
    assert not m[frame.depth_m == 0].any()


def test_no_discs_and_far_discs_mask_nothing(frame) -> None:
    k, t = SPEC.intrinsics(), frame.world_from_camera
    assert not body_mask(frame.depth_m, k, t, np.empty((0, 3))).any()
    assert not body_mask(frame.depth_m, k, t, np.array([[-3.0, -3.0, 0.3]])).any()
    with pytest.raises(ValueError):
        body_mask(frame.depth_m, k, t, np.array([[0.0, 0.0, -1.0]]))


def test_masked_tsdf_has_no_robot(frame) -> None:
    k, t = SPEC.intrinsics(), frame.world_from_camera
    m = body_mask(frame.depth_m, k, t, np.array([[2.0, 0.3, 0.3]]), margin=0.02)
    for mask, expect in ((None, True), (m, False)):
        tsdf = TSDFMap(TSDFParams(block_count=4000))
        tsdf.integrate(frame.depth_m, k, t, 5.0, mask=mask)
        p = tsdf.extract_points()
        inside = (np.hypot(p[:, 0] - 2.0, p[:, 1] - 0.3) < 0.35) & (p[:, 2] > 0.1) & (p[:, 2] < 1.1)
        assert bool(inside.sum() > 100) is expect


def _full_mask(depth, k, t, discs, height, margin):
    """The mask by brute force: every pixel back-projected and tested against every cylinder."""
    from center.mapping.tsdf import backproject

    pts = backproject(depth, k, t).reshape(-1, 3)
    ok = np.isfinite(pts[:, 2]) & (pts[:, 2] >= -margin) & (pts[:, 2] <= height + margin)
    d2 = (pts[:, None, 0] - discs[None, :, 0]) ** 2 + (pts[:, None, 1] - discs[None, :, 1]) ** 2
    return (ok & np.any(d2 <= (discs[None, :, 2] + margin) ** 2, axis=1)).reshape(depth.shape)


def test_the_view_test_skips_only_frames_that_see_no_cylinder() -> None:
    """Frames are skipped without back-projection when no cylinder can be in view; over random cameras and
    robots (ahead, behind, beside, straddling the camera plane, beyond the farthest return) the mask is
    the brute-force one every time, and both outcomes occur."""
    rng = np.random.default_rng(7)
    k = SPEC.intrinsics()
    seen = skipped = 0
    for _ in range(300):
        cam = np.array([*rng.uniform(-3, 3, 2), 1.05])
        pose = look_pose(cam, float(rng.uniform(-np.pi, np.pi)), float(rng.uniform(-0.6, 0.3)))
        depth = np.where(rng.random((SPEC.height, SPEC.width)) < 0.9,
                         rng.uniform(0.3, float(rng.uniform(0.5, 5.0)), (SPEC.height, SPEC.width)), 0.0)
        discs = np.column_stack([cam[:2] + rng.uniform(-4, 4, (3, 2)), rng.uniform(0.1, 0.5, 3)])
        want = _full_mask(depth, k, pose, discs, 1.2, 0.05)
        got = body_mask(depth, k, pose, discs, height=1.2, margin=0.05)
        assert np.array_equal(got, want)
        seen += bool(want.any())
        skipped += not _in_view(discs, 1.2, 0.05, k, pose, depth)
    assert seen > 20 and skipped > 100  # the skip is taken, and never where a cylinder was in view
