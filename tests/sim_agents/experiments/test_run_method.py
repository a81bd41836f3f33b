"""``run_method``: the harness-level methods (NBO x1 divided by the fleet, NBO x4 on isolated regions)."""

from __future__ import annotations

import numpy as np
import pytest

from center.evaluation.objects import mean_scores, object_metrics
from sim_agents.experiments import EXPERIMENT_METHODS, run_method
from sim_agents.experiments.methods import split_regions
from sim_agents.scenes import Scene, two_room_scene

SMALL = {"sim": {"head_camera": {"width": 96, "height": 72}, "hand_camera": {"width": 96, "height": 72}}}


@pytest.fixture(scope="module")
def scene() -> Scene:
    return two_room_scene(samples_per_object=300)


def test_every_paper_method_is_runnable() -> None:
    paper = {"ours", "dong", "nbo1", "nbo4", "nosw-3e1r", "nosw-2e2r", "nosw-1e3r", "nore", "noex", "noflow"}
    assert paper <= set(EXPERIMENT_METHODS)


def test_unknown_method_and_bad_fleet_are_refused(scene: Scene) -> None:
    with pytest.raises(ValueError, match="unknown method"):
        run_method(scene, "magic")
    with pytest.raises(ValueError, match="robots"):
        run_method(scene, "ours", robots=0)


def test_regions_cover_the_floor_and_each_start_lies_in_its_own(scene: Scene) -> None:
    split = split_regions(scene, 2, seed=0)
    assert split.centres.shape == (2, 2) and split.poses.shape == (2, 3)
    assert len(split.points) == len(split.labels) and set(split.labels.tolist()) == {0, 1}
    assert abs(split.centres[0, 0] - split.centres[1, 0]) > 2.0  # the two rooms, not two halves of one
    gt = scene.ground_truth()
    ij = gt.world_to_cell(split.poses[:, :2])
    assert gt.reachable[ij[:, 0], ij[:, 1]].all()
    nearest = np.argmin(np.linalg.norm(split.poses[:, None, :2] - split.points[None], axis=2), axis=1)
    assert split.labels[nearest].tolist() == [0, 1]
    assert split.area_m2().sum() == pytest.approx(len(split.points) * 0.25**2)


def test_regions_follow_the_floor_not_the_straight_line() -> None:
    """A U-shaped floor: the arms' tips are close by straight line but far apart along the floor. Each region
    must be one connected piece; a straight-line (Voronoi) split would give a region both tips."""
    from scipy import ndimage

    from sim_agents.scenes import generate_scene

    for size, seed in (("small", 0), ("medium", 1), ("large", 0)):
        scene = generate_scene(size, seed)
        split = split_regions(scene, 4, seed=seed)
        step = 0.25
        ij = np.round((split.points - split.points.min(axis=0)) / step).astype(int)
        for k in range(4):
            grid = np.zeros(ij.max(axis=0) + 1, dtype=bool)
            grid[tuple(ij[split.labels == k].T)] = True
            assert ndimage.label(grid)[1] == 1, f"{size} seed {seed}: region {k} is in pieces"
        area = split.area_m2()
        assert area.min() > 0.2 * area.sum() / 4


def test_nbo4_runs_isolated_regions_and_merges_them(scene: Scene) -> None:
    run = run_method(scene, "nbo4", robots=2, seed=0, overrides=SMALL, max_sim_s=900)
    m = run.metrics
    assert m["terminated"] and m["robots_count"] == 2 and len(m["regions"]) == 2
    assert sorted(run.trails) == ["r0", "r1"]
    assert m["t_c_min"] == pytest.approx(max(r["t_c_min"] for r in m["regions"]))
    assert m["d_c_m"] == pytest.approx(sum(r["distance_m"] for r in m["robots"]))
    assert m["explored_fraction"] >= max(r["explored_fraction"] for r in m["regions"])  # the union
    assert m["explored_fraction"] > 0.95
    assert 0.0 <= m["t_lb"] < 1.0 and m["o_comp"] > 0.0
    # the united clouds are what it was scored on (saved with the run, for bench --rescore)
    again = object_metrics(run.clouds, {int(i): np.asarray(p, float) for i, p in scene.gt_samples.items()},
                           m["o_comp_tau_m"], matching=run.matching)
    assert mean_scores(again)[0] == pytest.approx(m["o_comp"])


def test_nbo1_is_one_robot_with_time_and_distance_shared_by_the_fleet(scene: Scene) -> None:
    run = run_method(scene, "nbo1", robots=4, seed=0, overrides=SMALL, max_sim_s=900)
    m = run.metrics
    assert m["divided_by"] == 4 and list(run.trails) == ["r0"]
    assert m["d_c_m"] == pytest.approx(m["robots"][0]["distance_m"] / 4)
