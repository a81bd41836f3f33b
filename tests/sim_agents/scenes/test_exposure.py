"""Ground truth holds only surface a sensor could see: faces on the floor and buried faces are left out."""

from __future__ import annotations

import numpy as np

from sim_agents.scenes import Scene
from sim_agents.scenes.exposure import cone_directions, exposed_mask, sample_exposed_instances
from sim_agents.scenes.model import CLASS_FLOOR, CLASS_OBJECT, SceneObject
from sim_agents.scenes.primitives import MeshBuilder, box
from sim_agents.scenes.sampling import sample_surface


def _floor_and_parts(parts: list[tuple[tuple[float, float, float], tuple[float, float, float]]]) -> Scene:
    """A 4 x 4 m floor slab (top at z = 0) with closed boxes of object 1 on it."""
    builder = MeshBuilder()
    builder.add(box((-2.0, -2.0, -0.2), (2.0, 2.0, 0.0)), 0, CLASS_FLOOR)
    for lo, hi in parts:
        builder.add(box(lo, hi), 1, CLASS_OBJECT)
    v, t, inst, cls = builder.build()
    lo = np.min([p[0] for p in parts], axis=0)
    hi = np.max([p[1] for p in parts], axis=0)
    return Scene(name="boxes", vertices=v, triangles=t, triangle_instance=inst, triangle_class=cls,
                 objects=[SceneObject(1, "table", "room", np.array(lo), np.array(hi))],
                 start_poses=np.array([[1.5, 1.5, 0.0]]), gt_samples={}, size_class="custom", seed=0, wall_height=2.5)


def test_cone_directions_are_unit_and_face_up() -> None:
    d = cone_directions(16)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    assert (d[:, 2] > 0).all() and np.allclose(d[0], [0, 0, 1])


def test_face_on_the_floor_is_hidden_and_the_top_is_exposed() -> None:
    scene = _floor_and_parts([((-0.5, -0.5, 0.0), (0.5, 0.5, 0.4))])
    grid = np.stack(np.meshgrid(np.linspace(-0.4, 0.4, 5), np.linspace(-0.4, 0.4, 5)), axis=-1).reshape(-1, 2)
    bottom = np.column_stack([grid, np.zeros(len(grid))])
    top = np.column_stack([grid, np.full(len(grid), 0.4)])
    side = np.column_stack([np.full(len(grid), 0.5), grid[:, 0], 0.05 + 0.3 * (grid[:, 1] + 0.4) / 0.8])
    assert not exposed_mask(scene, bottom, np.tile([0, 0, -1.0], (len(grid), 1))).any()
    assert exposed_mask(scene, top, np.tile([0, 0, 1.0], (len(grid), 1))).all()
    assert exposed_mask(scene, side, np.tile([1.0, 0, 0], (len(grid), 1))).all()


def test_a_back_close_to_a_wall_is_hidden_and_one_farther_off_is_seen() -> None:
    # a 1 m box 5 cm in front of a wall (x = 0.55 .. 0.8) and another 45 cm in front of it
    scene = _floor_and_parts([((-0.5, -1.5, 0.0), (0.5, -0.5, 0.8)), ((-0.5, 0.5, 0.0), (0.1, 1.5, 0.8)),
                              ((0.55, -2.0, 0.0), (0.8, 2.0, 2.0))])
    backs = np.array([[0.5, -1.0, 0.4], [0.5, -0.8, 0.2], [0.1, 1.0, 0.4], [0.1, 0.8, 0.2]])
    seen = exposed_mask(scene, backs, np.tile([1.0, 0, 0], (4, 1)))
    assert seen.tolist() == [False, False, True, True]


def test_face_buried_in_another_part_is_hidden() -> None:
    # a leg whose top face lies inside the table top; the top's underside over the leg is pressed on it
    scene = _floor_and_parts([((-0.6, -0.6, 0.7), (0.6, 0.6, 0.75)), ((-0.05, -0.05, 0.0), (0.05, 0.05, 0.72))])
    leg_top = np.array([[0.0, 0.0, 0.72], [0.03, -0.02, 0.72]])
    assert not exposed_mask(scene, leg_top, np.tile([0, 0, 1.0], (2, 1))).any()
    under_free = np.array([[0.4, 0.4, 0.7]])
    assert exposed_mask(scene, under_free, np.array([[0, 0, -1.0]])).all()


def test_samples_cover_only_exposed_surface_uniformly() -> None:
    scene = _floor_and_parts([((-0.5, -0.5, 0.0), (0.5, 0.5, 0.5))])  # 1 x 1 x 0.5 m: 3 m^2 visible
    gt = sample_exposed_instances(scene, [1], np.random.default_rng(0), samples_per_object=3000)[1]
    assert gt.shape == (3000, 3) and gt.dtype == np.float32
    on_bottom = np.abs(gt[:, 2]) < 1e-6
    assert not on_bottom.any()
    on_top = np.abs(gt[:, 2] - 0.5) < 1e-6
    assert abs(on_top.mean() - 1.0 / 3.0) < 0.03  # the top is 1 of the 3 visible m^2


def test_generated_scene_ground_truth_leaves_out_hidden_faces(small_scene: Scene) -> None:
    order = np.argsort(small_scene.triangle_instance, kind="stable")
    plain_low = []
    for obj in small_scene.objects:
        gt = small_scene.gt_samples[obj.instance_id]
        assert len(gt) > 0
        assert (gt[:, 2] < 0.005).mean() < 0.005, obj.category  # nothing on the faces resting on the floor
        tris = small_scene.triangles[order[small_scene.triangle_instance[order] == obj.instance_id]]
        plain = sample_surface(small_scene.vertices, tris, 2000, np.random.default_rng(1))
        plain_low.append((plain[:, 2] < 0.005).mean())
    assert max(plain_low) > 0.05  # plain sampling would have put samples there


def test_an_underside_only_a_camera_on_the_floor_could_see_is_hidden() -> None:
    """A bed frame's underside 12 cm up: every free ray runs down to the floor, where a camera would stand
    below 0.1 m. The same slab half a metre up has an underside a camera can look up at."""
    low = _floor_and_parts([((-1.0, -1.0, 0.12), (1.0, 1.0, 0.3))])
    high = _floor_and_parts([((-1.0, -1.0, 0.5), (1.0, 1.0, 0.7))])
    under = np.array([[0.0, 0.0, 0.0], [0.5, -0.3, 0.0], [0.9, 0.9, 0.0]])
    down = np.tile([0, 0, -1.0], (3, 1))
    assert not exposed_mask(low, under + [0, 0, 0.12], down).any()
    assert exposed_mask(low, under + [0, 0, 0.12], down, camera_clearance=0.0).all()  # the old test's answer
    assert exposed_mask(high, under + [0, 0, 0.5], down).all()
    # the low slab's sides still see out (their upward rays leave the mesh)
    side = np.array([[1.0, 0.0, 0.17], [1.0, 0.5, 0.25]])
    assert exposed_mask(low, side, np.tile([1.0, 0, 0], (2, 1))).all()
