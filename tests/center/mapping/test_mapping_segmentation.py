"""Segmenters: ground-truth labels and the label-free geometric segmenter on generated apartments."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from scipy.spatial import cKDTree

from center.evaluation import DEFAULT_TAU, match_instances
from center.mapping import (
    FrameView,
    GeometricParams,
    GeometricSegmenter,
    GroundTruthSegmenter,
    ObjectMap,
    backproject,
)
from sim_agents.params import HEAD_CAMERA, BodySpec
from sim_agents.scenes import generate_scene, two_room_scene
from sim_agents.sensors import head_camera_pose, render_depth

SPEC = HEAD_CAMERA


def _render(scene, x: float, y: float, theta: float, tilt: float):
    pose = head_camera_pose(x, y, theta, tilt, BodySpec())
    r = render_depth(scene.raycasting_scene(), scene.triangle_instance, SPEC, pose)
    return r, backproject(r.depth_m, SPEC.intrinsics(), pose, 2)


def test_ground_truth_segmenter_uses_the_ids() -> None:
    scene = two_room_scene(samples_per_object=100)
    r, pts = _render(scene, 0.8, 4.2, math.atan2(-1.7, 1.2), -0.45)
    inst = r.instance[::2, ::2]
    view = FrameView(camera_position=r.world_from_camera[:3, 3], instance=inst,
                     instance_categories={1: "table", 2: "chair"})
    seg = GroundTruthSegmenter().segment(pts, view)
    assert seg.labels.shape == inst.shape and seg.labels.dtype == np.int32
    assert set(seg.instance_hint.values()) == {1, 2}
    for s, g in seg.instance_hint.items():
        assert np.array_equal(seg.labels == s, inst == g)
        assert seg.categories[s] == {1: "table", 2: "chair"}[g]
    assert np.all(seg.labels[inst <= 0] == -1)
    empty = GroundTruthSegmenter().segment(pts, FrameView(camera_position=np.zeros(3)))
    assert np.all(empty.labels == -1)


def test_geometric_segmenter_separates_table_and_chair() -> None:
    scene = two_room_scene(samples_per_object=100)
    seg = GeometricSegmenter()
    r, pts = _render(scene, 0.8, 4.2, math.atan2(-1.7, 1.2), -0.45)
    out = seg.segment(pts, FrameView(camera_position=r.world_from_camera[:3, 3]))
    inst = r.instance[::2, ::2]
    assert out.instance_hint is None and set(out.categories.values()) <= {"unknown"}
    for g in (1, 2):
        ids, cnt = np.unique(out.labels[(inst == g) & (out.labels >= 0)], return_counts=True)
        assert cnt.sum() > 0.6 * np.sum(inst == g), g  # most object pixels are kept
        main = ids[np.argmax(cnt)]
        assert np.mean(inst[out.labels == main] == g) > 0.9, g  # and the main segment is that object
    floor = pts[..., 2] < 0.02
    assert np.all(out.labels[floor] == -1)
    assert seg.ceiling_z is None or seg.ceiling_z > 2.3


def test_geometric_params_validate() -> None:
    with pytest.raises(ValueError):
        GeometricParams(voxel_size=-1.0)
    with pytest.raises(ValueError):
        GeometricParams(min_cluster_voxels=0)


def _scan(scene, spacing: float):
    """Head frames on a grid of reachable poses x 6 yaws x 2 tilts; returns the object map, the
    segmenter and the observed points (within the segmenter's range)."""
    grid = scene.ground_truth()
    lo, hi = scene.bounds()
    xy = np.array([(x, y) for x in np.arange(lo[0] + 0.5, hi[0], spacing)
                   for y in np.arange(lo[1] + 0.5, hi[1], spacing)])
    xy = xy[grid.is_reachable(xy)]
    om, seg, seen = ObjectMap(), GeometricSegmenter(), []
    for x, y in xy:
        for theta in np.arange(6) * math.pi / 3:
            for tilt in (-0.45, 0.0):
                r, pts = _render(scene, x, y, theta, tilt)
                view = FrameView(camera_position=r.world_from_camera[:3, 3])
                om.integrate(view, pts, seg.segment(pts, view))
                p = pts.reshape(-1, 3)
                p = p[np.isfinite(p[:, 0])]
                seen.append(p[np.linalg.norm(p - view.camera_position, axis=1) <= seg.params.max_depth])
    return om, seg, np.vstack(seen)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [int(s) for s in os.environ.get("ASYNCSCAN_SEG_SEEDS", "0").split(",")])
def test_geometric_segmenter_finds_the_scanned_objects(seed: int) -> None:
    scene = generate_scene("medium", seed)
    om, seg, seen = _scan(scene, spacing=2.0)
    om.prune(seg.is_structure)
    tree = cKDTree(seen)
    scanned = {g: float(np.mean(tree.query(s)[0] <= DEFAULT_TAU)) for g, s in scene.gt_samples.items()}
    eligible = [g for g, share in scanned.items() if share >= 0.5]
    assert len(eligible) >= 10
    pairs = match_instances(om.clouds(), scene.gt_samples)
    found = {g for g in pairs.values() if g is not None}
    spurious = [r for r, g in pairs.items() if g is None]
    assert len([g for g in eligible if g in found]) >= 0.9 * len(eligible)
    assert len(spurious) <= 0.1 * len(pairs), spurious
