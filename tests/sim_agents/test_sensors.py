"""Sensor rendering against a small analytic box room (6 x 4 x 2.5 m, one 0.6 x 0.6 x 0.8 m box)."""

from __future__ import annotations

import math

import numpy as np
import open3d as o3d
import pytest

from sim_agents.params import HAND_CAMERA, HEAD_CAMERA, BodySpec, CameraSpec, LidarSpec, NoiseSpec
from sim_agents.sensors import (
    camera_in_solid,
    camera_rays,
    depth_to_points,
    depth_to_uint16_mm,
    hand_camera_pose,
    head_camera_pose,
    look_pose,
    render_depth,
    scan_lidar,
    tilt_sweep_angles,
    uint16_mm_to_depth,
)

ROOM = (6.0, 4.0, 2.5)
BOX_MIN = np.array([4.0, 1.7, 0.0])
BOX_MAX = np.array([4.6, 2.3, 0.8])
T = 0.1  # wall thickness

# 12 triangles of an axis-aligned box, outward-facing.
_BOX_TRIS = np.array(
    [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
     [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]],
    dtype=np.uint32,  # RaycastingScene.add_triangles requires uint32 indices
)


def _box(lo, hi):
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], dtype=np.float32)
    return v, _BOX_TRIS


def box_room():
    """-> (RaycastingScene, triangle_instance). Structure = instance 0, the box = instance 1."""
    lx, ly, lz = ROOM
    parts = [
        ((-T, -T, -T), (lx + T, ly + T, 0.0), 0),  # floor
        ((-T, -T, lz), (lx + T, ly + T, lz + T), 0),  # ceiling
        ((-T, -T, 0.0), (0.0, ly + T, lz), 0),  # wall x=0
        ((lx, -T, 0.0), (lx + T, ly + T, lz), 0),  # wall x=lx
        ((0.0, -T, 0.0), (lx, 0.0, lz), 0),  # wall y=0
        ((0.0, ly, 0.0), (lx, ly + T, lz), 0),  # wall y=ly
        (tuple(BOX_MIN), tuple(BOX_MAX), 1),
    ]
    verts, tris, inst = [], [], []
    for lo, hi, iid in parts:
        v, t = _box(lo, hi)
        tris.append(t + np.uint32(sum(len(x) for x in verts)))
        verts.append(v)
        inst.append(np.full(len(t), iid, dtype=np.int32))
    rc = o3d.t.geometry.RaycastingScene()
    rc.add_triangles(o3d.core.Tensor(np.concatenate(verts)), o3d.core.Tensor(np.concatenate(tris)))
    return rc, np.concatenate(inst)


@pytest.fixture(scope="module")
def room():
    return box_room()


BODY = BodySpec()


def test_pose_axes_are_opencv():
    t = look_pose(np.array([1.0, 2.0, 3.0]), math.pi / 2, 0.0)
    np.testing.assert_allclose(t[:3, 2], [0, 1, 0], atol=1e-12)  # forward = +y
    np.testing.assert_allclose(t[:3, 0], [1, 0, 0], atol=1e-12)  # right = +x when facing +y
    np.testing.assert_allclose(t[:3, 1], [0, 0, -1], atol=1e-12)  # down
    np.testing.assert_allclose(np.linalg.det(t[:3, :3]), 1.0)
    up = look_pose(np.zeros(3), 0.0, 0.3)
    assert up[2, 2] == pytest.approx(math.sin(0.3))  # positive tilt looks up
    h = head_camera_pose(1.0, 2.0, 0.0, 0.0, BODY)
    assert h[2, 3] == pytest.approx(BODY.head_camera_height)
    with pytest.raises(ValueError):
        hand_camera_pose(0, 0, 1, 0, 2.0)


def test_camera_rays_shape_and_center():
    spec = HEAD_CAMERA.scaled(33, 21)  # odd size: the centre pixel sits on the optical axis
    rays = camera_rays(spec, head_camera_pose(1.0, 1.0, 0.0, 0.0, BODY)).numpy()
    assert rays.shape == (21, 33, 6)
    np.testing.assert_allclose(rays[10, 16, 3:], [1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(rays[0, 0, :3], [1.0, 1.0, BODY.head_camera_height], atol=1e-6)


def test_wall_depth_is_z_depth_everywhere(room):
    rc, inst = room
    # 1 m in front of wall x=0, centred: the whole view is that wall, so every pixel has z-depth 1.
    pose = look_pose(np.array([1.0, 2.0, 1.25]), math.pi, 0.0)
    r = render_depth(rc, inst, HEAD_CAMERA, pose)
    assert r.depth_m.dtype == np.float32 and r.depth_m.shape == (240, 320)
    assert r.instance.dtype == np.int32
    np.testing.assert_allclose(r.depth_m, 1.0, atol=1e-5)
    assert np.all(r.instance == 0)


def test_box_instance_and_depth(room):
    rc, inst = room
    spec = HEAD_CAMERA.scaled(65, 49)
    r = render_depth(rc, inst, spec, look_pose(np.array([2.0, 2.0, 0.4]), 0.0, 0.0))
    assert r.instance[24, 32] == 1
    assert r.depth_m[24, 32] == pytest.approx(2.0, abs=1e-5)
    assert (r.instance == 1).sum() > 100 and (r.instance == 0).sum() > 100
    # Every box pixel back-projects onto the box surface.
    pts = depth_to_points(np.where(r.instance == 1, r.depth_m, 0), spec, r.world_from_camera)
    assert np.all(pts >= BOX_MIN - 1e-4) and np.all(pts <= BOX_MAX + 1e-4)


def test_camera_inside_a_solid_measures_nothing(room):
    """A camera inside the box (an arm pushed into furniture) sees only the box's inside: no returns."""
    rc, inst = room
    spec = HAND_CAMERA.scaled(40, 30)  # the box's faces lie 0.3-0.4 m from its centre: within range
    centre = 0.5 * (BOX_MIN + BOX_MAX)
    inside = render_depth(rc, inst, spec, look_pose(centre, 0.0, 0.0))
    assert np.all(inside.depth_m == 0) and np.all(inside.instance == -1)
    assert inside.backface_pixels == spec.width * spec.height and inside.in_solid
    # the same camera just outside the box, looking at it, sees its face; no back face anywhere
    outside = render_depth(rc, inst, spec, look_pose(np.array([BOX_MIN[0] - 0.3, centre[1], 0.4]), 0.0, 0.0))
    assert outside.backface_pixels == 0 and not outside.in_solid
    assert np.all(outside.instance == 1) and np.allclose(outside.depth_m, 0.3, atol=1e-5)


def test_a_camera_inside_one_of_two_stacked_solids_measures_nothing() -> None:
    """A mattress on its frame: the frame's top and the mattress's bottom share a plane. From inside the
    mattress the rays that go down meet the frame's top, a front face; the frame still measures nothing."""
    frame_v, frame_t = _box((0.0, 0.0, 0.12), (2.0, 1.5, 0.32))
    top_v, top_t = _box((0.0, 0.0, 0.32), (2.0, 1.5, 0.72))
    rc = o3d.t.geometry.RaycastingScene()
    rc.add_triangles(o3d.core.Tensor(np.concatenate([frame_v, top_v])),
                     o3d.core.Tensor(np.concatenate([frame_t, top_t + np.uint32(8)])))
    inst = np.ones(24, dtype=np.int32)
    spec = HAND_CAMERA.scaled(40, 30)
    down = look_pose(np.array([1.0, 0.75, 0.70]), 0.0, -math.pi / 2)  # inside the mattress, looking down
    r = render_depth(rc, inst, spec, down)
    assert r.in_solid and np.all(r.depth_m == 0) and np.all(r.instance == -1)
    # inside the frame looking up every ray meets the mattress's underside, a front face: the probes tell
    up = look_pose(np.array([1.0, 0.75, 0.13]), 0.3, math.pi / 2)
    r = render_depth(rc, inst, spec, up)
    assert r.backface_pixels == 0 and r.in_solid and np.all(r.depth_m == 0) and np.all(r.instance == -1)
    assert camera_in_solid(rc, np.array([1.0, 0.75, 0.13])) and camera_in_solid(rc, np.array([1.0, 0.75, 0.5]))
    assert not camera_in_solid(rc, np.array([1.0, 0.75, 0.9])) and not camera_in_solid(rc, np.array([-0.5, 0.7, 0.3]))
    assert render_depth(rc, inst, spec, look_pose(np.array([1.0, 0.75, 1.2]), 0.0, -math.pi / 2)).instance.min() == 1


def test_out_of_range_gives_no_return(room):
    rc, inst = room
    far = render_depth(rc, inst, HAND_CAMERA.scaled(40, 30), look_pose(np.array([3.0, 2.0, 1.25]), math.pi, 0))
    assert np.all(far.depth_m == 0) and np.all(far.instance == -1)  # wall at 3 m > 1.5 m max
    near = render_depth(rc, inst, HEAD_CAMERA.scaled(40, 30), look_pose(np.array([0.2, 2.0, 1.25]), math.pi, 0))
    assert np.all(near.depth_m == 0) and np.all(near.instance == -1)  # 0.2 m < 0.35 m min
    # Partially out of range: only valid pixels are within [min, max].
    r = render_depth(rc, inst, HEAD_CAMERA, head_camera_pose(0.5, 0.5, math.pi / 4, -0.5, BODY))
    valid = r.depth_m > 0
    assert valid.any() and (~valid).any()
    assert r.depth_m[valid].min() >= HEAD_CAMERA.min_range_m
    assert r.depth_m[valid].max() <= HEAD_CAMERA.max_range_m
    assert np.all((r.instance == -1) == ~valid)


def test_outside_scene_no_hit():
    rc = o3d.t.geometry.RaycastingScene()
    v, t = _box((0, 0, 0), (1, 1, 1))
    rc.add_triangles(o3d.core.Tensor(v), o3d.core.Tensor(t))
    r = render_depth(rc, np.zeros(12, np.int32), HEAD_CAMERA.scaled(20, 10), look_pose(np.array([3, 3, 3]), 0, 0))
    assert np.all(r.depth_m == 0) and np.all(r.instance == -1)


def test_tilt_sees_ceiling_and_floor(room):
    rc, inst = room
    spec = HEAD_CAMERA

    def top_bottom_z(tilt):
        r = render_depth(rc, inst, spec, head_camera_pose(2.0, 2.0, math.pi, tilt, BODY))  # wall x=0 at 2 m
        top = depth_to_points(np.where(np.arange(spec.height)[:, None] == 0, r.depth_m, 0), spec, r.world_from_camera)
        bot = depth_to_points(
            np.where(np.arange(spec.height)[:, None] == spec.height - 1, r.depth_m, 0), spec, r.world_from_camera
        )
        return top[:, 2], bot[:, 2]

    lo, hi = BODY.head_tilt_range_rad
    top, _ = top_bottom_z(hi)
    np.testing.assert_allclose(top, ROOM[2], atol=1e-4)  # tilted up: top row on the ceiling
    top, bot = top_bottom_z(0.0)
    assert np.all(top < ROOM[2] - 0.1) and np.all(bot > 0.05)  # level: top and bottom rows on the wall
    _, bot = top_bottom_z(lo)
    np.testing.assert_allclose(bot, 0.0, atol=1e-4)  # tilted down: bottom row on the floor


@pytest.mark.parametrize("spec", [HEAD_CAMERA, HAND_CAMERA.scaled(160, 120), CameraSpec(vfov_deg=None)])
def test_back_projection_matches_ray_hits(room, spec):
    rc, inst = room
    pose = hand_camera_pose(2.5, 1.2, 0.9, 0.7, -0.4)
    r = render_depth(rc, inst, spec, pose)
    rays = camera_rays(spec, pose)
    ans = rc.cast_rays(rays)
    rn = rays.numpy().astype(np.float64)
    hits = rn[..., :3] + rn[..., 3:] * ans["t_hit"].numpy()[..., None].astype(np.float64)
    valid = r.depth_m > 0
    assert valid.sum() > 1000
    pts = depth_to_points(r.depth_m, spec, pose)
    np.testing.assert_allclose(pts, hits[valid], atol=2e-5)
    # stride picks the row-major subsampled pixels
    pts2 = depth_to_points(r.depth_m, spec, pose, stride=3)
    np.testing.assert_allclose(pts2, hits[::3, ::3][valid[::3, ::3]], atol=2e-5)


def test_back_projection_on_wall_plane(room):
    rc, inst = room
    pose = look_pose(np.array([1.5, 2.0, 1.2]), math.pi + 0.2, 0.1)  # oblique view of wall x=0
    spec = HEAD_CAMERA.scaled(64, 48)
    r = render_depth(rc, inst, spec, pose)
    pts = depth_to_points(r.depth_m, spec, pose)
    assert len(pts) == spec.width * spec.height
    np.testing.assert_allclose(pts[:, 0], 0.0, atol=1e-5)


def test_noise_in_render(room):
    rc, inst = room
    pose = look_pose(np.array([1.0, 2.0, 1.25]), math.pi, 0.0)
    a = render_depth(rc, inst, HEAD_CAMERA, pose, np.random.default_rng(3), NoiseSpec())
    b = render_depth(rc, inst, HEAD_CAMERA, pose, np.random.default_rng(3), NoiseSpec())
    np.testing.assert_array_equal(a.depth_m, b.depth_m)
    assert 0.0005 < float(np.std(a.depth_m)) < 0.005
    with pytest.raises(ValueError):
        render_depth(rc, inst, HEAD_CAMERA, pose, None, NoiseSpec())
    same = render_depth(rc, inst, HEAD_CAMERA, pose, None, NoiseSpec(enabled=False))
    np.testing.assert_allclose(same.depth_m, 1.0, atol=1e-5)


def test_uint16_roundtrip():
    d = np.array([[0.0, 1.2344, 65.6, np.nan], [0.0004, 0.0006, 5.0, np.inf]], dtype=np.float32)
    u = depth_to_uint16_mm(d)
    assert u.dtype == np.uint16
    np.testing.assert_array_equal(u, [[0, 1234, 0, 0], [0, 1, 5000, 0]])
    back = uint16_mm_to_depth(u)
    assert back.dtype == np.float32
    np.testing.assert_allclose(back, [[0, 1.234, 0, 0], [0, 0.001, 5.0, 0]], atol=1e-6)


def _expected_ranges(x, y, z, world_angles):
    """Analytic ranges: exit distance from the room rectangle, or entry into the box if it is lower."""
    dx, dy = np.cos(world_angles), np.sin(world_angles)
    with np.errstate(divide="ignore"):
        tx = np.where(dx > 0, (ROOM[0] - x) / dx, np.where(dx < 0, -x / dx, np.inf))
        ty = np.where(dy > 0, (ROOM[1] - y) / dy, np.where(dy < 0, -y / dy, np.inf))
    r = np.minimum(tx, ty)
    if BOX_MIN[2] <= z <= BOX_MAX[2]:
        with np.errstate(divide="ignore", invalid="ignore"):
            t1x, t2x = (BOX_MIN[0] - x) / dx, (BOX_MAX[0] - x) / dx
            t1y, t2y = (BOX_MIN[1] - y) / dy, (BOX_MAX[1] - y) / dy
        tmin = np.maximum(np.minimum(t1x, t2x), np.minimum(t1y, t2y))
        tmax = np.minimum(np.maximum(t1x, t2x), np.maximum(t1y, t2y))
        hit = (tmax >= tmin) & (tmin > 0)
        r = np.where(hit, np.minimum(r, tmin), r)
    return r


def test_lidar_matches_geometry(room):
    rc, _ = room
    spec = LidarSpec()
    x, y, th = 2.0, 1.5, 0.3
    scan = scan_lidar(rc, spec, x, y, th)
    assert scan.angles.dtype == np.float32 and scan.ranges.shape == (360,)
    assert scan.angles[0] == pytest.approx(-math.pi)
    assert np.all(np.diff(scan.angles) > 0)
    expected = _expected_ranges(x, y, spec.height, scan.angles.astype(np.float64) + th)
    assert np.isfinite(scan.ranges).all()
    np.testing.assert_allclose(scan.ranges, expected, atol=1e-4)
    # the box is actually seen (some beams shorter than the room)
    room_only = _expected_ranges(x, y, 10.0, scan.angles.astype(np.float64) + th)
    assert (scan.ranges < room_only - 0.1).sum() >= 5
    noisy = scan_lidar(rc, spec, x, y, th, rng=np.random.default_rng(0))
    assert float(np.std(noisy.ranges - scan.ranges)) == pytest.approx(spec.noise_std, rel=0.25)


def test_lidar_range_limits(room):
    rc, _ = room
    short = LidarSpec(num_beams=90, fov_deg=180, max_range=1.0)
    scan = scan_lidar(rc, short, 3.0, 2.0, 0.0)
    assert scan.angles[0] == pytest.approx(-math.pi / 2) and scan.angles[-1] == pytest.approx(math.pi / 2)
    assert np.all(np.isinf(scan.ranges))  # nearest wall is 2 m away
    empty = o3d.t.geometry.RaycastingScene()
    v, t = _box((0, 0, 0), (1, 1, 1))
    empty.add_triangles(o3d.core.Tensor(v), o3d.core.Tensor(t))
    assert np.all(np.isinf(scan_lidar(empty, LidarSpec(), 50.0, 50.0, 0.0).ranges))


def test_tilt_sweep():
    a = tilt_sweep_angles(BODY, 5)
    np.testing.assert_allclose(a, np.radians(np.linspace(-35, 15, 5)))
    assert tilt_sweep_angles(BODY, 1)[0] == 0.0
    with pytest.raises(ValueError):
        tilt_sweep_angles(BODY, 0)


def test_bad_inputs():
    with pytest.raises(ValueError):
        depth_to_points(np.zeros((10, 10)), HEAD_CAMERA, np.eye(4))
    with pytest.raises(ValueError):
        depth_to_points(np.zeros((240, 320)), HEAD_CAMERA, np.eye(4), stride=0)
    with pytest.raises(ValueError):
        camera_rays(HEAD_CAMERA, np.eye(3))
