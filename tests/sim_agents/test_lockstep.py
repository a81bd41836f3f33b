"""Lockstep missions: they end by themselves, explore the scene, and are deterministic by seed."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from protocol import TaskKind
from sim_agents.experiments.suite import SMALL_CAMERAS
from sim_agents.lockstep import LockstepConfig, run_lockstep
from sim_agents.scenes import generate_scene, two_room_scene

CONTRACT_KEYS = {"terminated", "explored_fraction", "t_c_min", "d_c_m", "d_lb", "t_lb", "o_comp", "o_rms",
                 "objects", "robots", "planning", "messages", "method", "seed", "scene", "robots_count"}


def _comparable(metrics: dict[str, Any]) -> dict[str, Any]:
    """Everything but wall-clock figures (planning latency, wall time)."""
    m = json.loads(json.dumps(metrics))
    m.pop("wall_s")
    m.pop("mission_id")
    for k in ("latency_ms_median", "latency_ms_p95", "latency_ms_max"):
        m["planning"].pop(k)
    return m


def test_same_seed_same_mission(tmp_path: Path) -> None:
    scene = two_room_scene(samples_per_object=200)
    tiny = SMALL_CAMERAS["sim"]  # determinism does not need full-size depth images
    a = run_lockstep(scene, LockstepConfig(robots=2, seed=5, sim=tiny), "a", tmp_path / "a")
    b = run_lockstep(scene, LockstepConfig(robots=2, seed=5, sim=tiny), "b", tmp_path / "b")
    assert a.metrics["terminated"]
    assert _comparable(a.metrics) == _comparable(b.metrics)
    paths_a = {r.id: [(t.kind, t.x, t.y, t.theta) for t in r.path] for r in a.core.robots.values()}
    paths_b = {r.id: [(t.kind, t.x, t.y, t.theta) for t in r.path] for r in b.core.robots.values()}
    assert paths_a == paths_b
    c = run_lockstep(scene, LockstepConfig(robots=2, seed=6, sim=tiny), "c", None)
    assert _comparable(c.metrics) != _comparable(a.metrics)  # the seed matters (sensor noise)


def test_outputs_on_disk(tmp_path: Path) -> None:
    scene = two_room_scene(samples_per_object=200)
    result = run_lockstep(scene, LockstepConfig(robots=3, seed=0), "disk", tmp_path)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert CONTRACT_KEYS <= set(metrics)
    assert metrics["robots_count"] == 3 and len(metrics["robots"]) == 3
    assert 0 < metrics["o_comp"] <= 100 and 0 < metrics["o_rms"] < 0.1
    assert {o["category"] for o in metrics["objects"]} == {"table", "chair", "shelf"}
    assert (tmp_path / "map.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "scene.ply").stat().st_size > 10_000
    assert sorted(p.name for p in (tmp_path / "objects").glob("*.ply")) == ["1-table.ply", "2-chair.ply", "3-shelf.ply"]
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    kinds = {e["type"] for e in events}
    assert {"mission_started", "robot_joined", "planning_round", "task_done", "mission_finished"} <= kinds
    assert result.metrics["explored_fraction"] >= 0.95


def test_reconstruction_tasks_raise_object_completeness() -> None:
    """The reconstructor mode at work: the same mission with and without reconstruction tasks."""
    scene = two_room_scene(samples_per_object=1000)
    # the geometric completer is the stricter judge on this tiny scene (the learned one, which appends
    # the scan to its prediction, finds its three objects complete from the explorers' views alone)
    mission = {"completer": "geometric"}
    # the paper's exploration score: the view gain's fewer, closer views leave the explorers at 92 % of this
    # tiny scene's three objects, too near the ceiling for a margin between the two missions
    paper = {"w_gain": 0.0}
    run = run_lockstep(scene, LockstepConfig(robots=2, seed=0, mission=mission, exploration=paper), "ours", None)
    ours = run.metrics
    # every reconstruction task names the hand camera's frames the center checked, its viewpoint first
    recon = [t for r in run.core.robots.values() for t in r.path if t.kind is TaskKind.RECONSTRUCTION]
    assert recon and all(t.views and tuple(t.views[0]) == tuple(t.viewpoint) for t in recon)
    nore = run_lockstep(scene, LockstepConfig(robots=2, seed=0, method="nore", mission=mission, exploration=paper),
                        "nore", None).metrics
    assert ours["terminated"] and nore["terminated"]
    assert ours["reconstruction"]["assessments"] > 0 and nore["reconstruction"]["assessments"] == 0
    assert sum(r["mode_switches"] for r in ours["robots"]) > 0
    assert sum(r["mode_switches"] for r in nore["robots"]) == 0
    # the head camera rides on the body: it is never inside a solid; the hand camera is counted when it is
    assert nore["camera_in_solid_frames"] == 0 and ours["camera_in_solid_frames"] >= 0
    # measured against what exploration left: the three objects sit near the ceiling (NoRe 93.5 % before the
    # MDMTSP's move search, 97.1 % with it; Ours 98.5 / 98.9 %), so the reconstruction tasks must at least
    # halve the surface exploration alone missed
    assert 100.0 - ours["o_comp"] <= 0.5 * (100.0 - nore["o_comp"])
    assert ours["o_rms"] <= nore["o_rms"] * 1.15


@pytest.mark.slow
def test_generated_apartment_is_explored_and_reconstructed_by_four_robots() -> None:
    """A whole generated apartment (small, to keep the suite short; the medium bar is benchmarked)."""
    scene = generate_scene("small", 2)
    result = run_lockstep(scene, LockstepConfig(robots=4, seed=2), "apartment", None, max_sim_s=3600)
    m = result.metrics
    assert m["terminated"], m["end_reason"]
    assert m["explored_fraction"] >= 0.95
    assert m["t_lb"] < 0.5 and all(r["tasks_done"] > 0 for r in m["robots"])
    assert m["o_comp"] > 40 and m["reconstruction"]["assessments"] > 0


def test_a_memory_bound_tsdf_gives_the_same_scene_mesh(tmp_path: Path) -> None:
    """A mission whose TSDF may hold only 4 MB pages tiles out and back and still writes the same scene.ply."""
    import open3d as o3d

    scene = two_room_scene(samples_per_object=200)
    tiny = SMALL_CAMERAS["sim"]
    free = run_lockstep(scene, LockstepConfig(robots=2, seed=1, sim=tiny), "free", tmp_path / "free")
    bounded = run_lockstep(scene, LockstepConfig(robots=2, seed=1, sim=tiny, mission={"tsdf_resident_mb": 4.0}),
                           "bounded", tmp_path / "bounded")
    paging = bounded.core.objects.tsdf.paging
    assert paging["tiles_written"] > 0 and paging["tiles_read"] > 0, paging
    assert bounded.metrics["memory_mb"]["tsdf_paged_to_disk"] > 0
    assert _comparable(free.metrics)["o_comp"] == _comparable(bounded.metrics)["o_comp"]
    a = o3d.io.read_triangle_mesh(str(tmp_path / "free" / "scene.ply"))
    b = o3d.io.read_triangle_mesh(str(tmp_path / "bounded" / "scene.ply"))
    assert len(a.triangles) == len(b.triangles) > 10_000
    assert abs(a.get_surface_area() - b.get_surface_area()) < 1e-6 * a.get_surface_area()


def test_solid_bodies_never_pass_through_each_other_and_the_mission_still_ends() -> None:
    """Three robots in the two-room scene (one 1 m doorway) with ``BodySpec.robot_contacts``: at no step do
    two bodies overlap, and the mission explores the scene and ends by itself."""
    import numpy as np

    from sim_agents.lockstep import build_lockstep

    sim = {**SMALL_CAMERAS["sim"], "body": {"robot_contacts": True}}
    world = build_lockstep(two_room_scene(samples_per_object=200), LockstepConfig(robots=3, seed=2, sim=sim), "solid")
    closest = np.inf
    try:
        while not world.core.done and world.t < 900.0:
            world.step()
            xy = np.array([d.pose()[:2] for d in world.drivers])
            gaps = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))[np.triu_indices(3, 1)]
            closest = min(closest, float(gaps.min()))
        assert world.core.done
        assert closest >= 2 * world.drivers[0].robot_radius - 1e-6
        assert world.core.evaluator(world.core.map) >= 0.95  # the share of the reachable floor explored
    finally:
        world.close()
