"""Reconstruction task generation (paper 4.2) on synthetic boxes and the two-room scene."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from center.generation import (
    VIEW_REJECTIONS,
    ObjectObservation,
    ReconstructionParams,
    ViewpointHistory,
    behind_observed_surface,
    camera_frames,
    coverage_floor,
    estimate_normals,
    generate_reconstruction_tasks,
    neighbour_angles,
    orient_normals_by_scan,
    rotated_about,
    score_object,
    view_coverage,
    visible_points,
)
from center.mapping import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from center.planning import PlanningGrid
from tests.center.grids import cell_centres, rect_grid

RES = 0.05
BOX_LO, BOX_HI = (2.7, 1.7, 0.0), (3.3, 2.3, 0.8)  # centre x = 3.0; the +x half is unseen
ROOM = (6.0, 4.0)


def box_surface(lo, hi, n: int, seed: int = 1) -> np.ndarray:
    """Uniform samples on the 5 visible faces of a box standing on the floor."""
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    s = hi - lo
    areas = np.array([s[1] * s[2], s[1] * s[2], s[0] * s[2], s[0] * s[2], s[0] * s[1]])
    face = rng.choice(5, size=n, p=areas / areas.sum())
    pts = lo + rng.random((n, 3)) * s
    pts[face == 0, 0], pts[face == 1, 0] = lo[0], hi[0]
    pts[face == 2, 1], pts[face == 3, 1] = lo[1], hi[1]
    pts[face == 4, 2] = hi[2]
    return pts


class FixedCompleter:
    """Stand-in for GR-Net: returns the ground-truth complete cloud whatever the input."""

    def __init__(self, cloud: np.ndarray) -> None:
        self.cloud = cloud

    def complete(self, points: np.ndarray) -> np.ndarray:
        assert points.shape == (2048, 3)
        return self.cloud


def make_grid(free_rects, wall_rects, unknown_rects=()) -> OccupancyGrid:
    """The test room ``ROOM``: rects painted free, then walls, then unknown."""
    return rect_grid(ROOM[0], ROOM[1], free_rects, wall_rects, unknown_rects, margin_m=8.0, resolution_m=RES)


T = 0.1
ROOM_WALLS = [(-T, -T, 6 + T, 0), (-T, 4, 6 + T, 4 + T), (-T, 0, 0, 4), (6, 0, 6 + T, 4)]
BOX_FOOT = (BOX_LO[0], BOX_LO[1], BOX_HI[0], BOX_HI[1])


@pytest.fixture(scope="module")
def full() -> np.ndarray:
    return box_surface(BOX_LO, BOX_HI, 6000)


@pytest.fixture(scope="module")
def half(full: np.ndarray) -> np.ndarray:
    return full[full[:, 0] < 3.0]


@pytest.fixture(scope="module")
def room():
    g = make_grid([(0, 0, 6, 4)], ROOM_WALLS + [BOX_FOOT])
    return g, PlanningGrid.from_occupancy(g, robot_radius=0.3, coarse_resolution=0.1)


def run(objs, completer, room, **kw):
    g, pg = room
    return generate_reconstruction_tasks(objs, completer, pg, ReconstructionParams(**kw), occupancy=g)


# ---------------------------------------------------------------- scoring
def test_scores_low_on_seen_side_high_on_unseen_side(full, half) -> None:
    sc = score_object(ObjectObservation(1, "box", half), FixedCompleter(full), ReconstructionParams())
    assert not isinstance(sc, str)
    c, s = sc.completed, sc.scores
    assert s.min() >= 0 and s.max() == pytest.approx(1.0)
    assert s[c[:, 0] < 2.95].mean() < 0.02
    assert s[c[:, 0] > 3.1].mean() > 0.4
    # the far back face is the most incomplete
    assert c[np.argmax(s), 0] == pytest.approx(BOX_HI[0], abs=0.05)


def test_tau_classifies_and_objects_are_ranked(full, half, room) -> None:
    quarter = full[(full[:, 0] < 3.0) & (full[:, 1] < 2.0)]
    objs = [
        ObjectObservation(1, "box", full),
        ObjectObservation(2, "box", half),
        ObjectObservation(3, "box", quarter),
    ]
    res = run(objs, FixedCompleter(full), room, max_tasks_per_object=1)
    by = {a.instance: a for a in res.objects}
    assert by[1].complete and by[1].n_tasks == 0 and by[1].mean_score < 0.2
    assert not by[2].complete and by[2].mean_score > 0.2 and by[2].n_tasks == 1
    assert not by[3].complete
    assert [a.instance for a in res.objects] == [3, 2, 1]
    assert by[1].completeness > by[2].completeness > by[3].completeness
    # tasks follow the object ranking
    assert [t.instance for t in res.tasks] == [3, 2]


def test_too_few_points_and_max_objects(full, half, room) -> None:
    objs = [ObjectObservation(5, "box", half[:5]), ObjectObservation(2, "box", half)]
    res = run(objs, FixedCompleter(full), room, max_objects_per_round=0)
    assert res.tasks == []
    reasons = {a.instance: a.reason for a in res.objects}
    assert reasons == {5: "too_few_points", 2: "not_selected"}


# ---------------------------------------------------------------- viewpoints
def test_first_viewpoint_looks_at_the_missing_side(full, half, room) -> None:
    p = ReconstructionParams()
    res = run([ObjectObservation(1, "box", half)], FixedCompleter(full), room)
    assert len(res.tasks) >= 2
    t0 = res.tasks[0]
    x, y, z, th, ph = t0.viewpoint
    f = camera_frames(np.array([th]), np.array([ph]))[0][0]
    assert t0.target[0] > 3.0  # the target lies on the unseen half
    assert x > BOX_HI[0]  # the camera is on the unseen side ...
    assert f[0] < -0.5  # ... looking back at it
    dist = np.linalg.norm(np.array(t0.target) - np.array([x, y, z]))
    assert p.recon_min_range_m <= dist <= p.recon_max_range_m
    # the optical axis passes through the target
    d = (np.array(t0.target) - np.array([x, y, z])) / dist
    assert np.allclose(d, f, atol=1e-9)


def check_reachable(tasks, pg: PlanningGrid, p: ReconstructionParams) -> None:
    assert tasks
    for t in tasks:
        x, y, z, th, ph = t.viewpoint
        base = np.array([[t.base_x, t.base_y]])
        assert pg.is_traversable(base)[0]
        reach = np.hypot(x - t.base_x, y - t.base_y)
        assert p.arm_min_reach_m - 1e-9 <= reach <= p.arm_reach_m + 1e-9
        assert p.arm_min_height <= z <= p.arm_max_height
        assert 0.0 <= th < 2 * np.pi and -np.pi / 2 <= ph <= np.pi / 2
        assert 0.0 <= t.base_theta < 2 * np.pi
        # the base faces the camera
        assert np.isclose(np.arctan2(y - t.base_y, x - t.base_x) % (2 * np.pi), t.base_theta)
        assert t.coverage > 0 and t.score_points > 0


def test_every_task_is_reachable(full, half, room) -> None:
    res = run([ObjectObservation(1, "box", half)], FixedCompleter(full), room)
    check_reachable(res.tasks, room[1], ReconstructionParams())


def test_wall_next_to_object_rejects_bases_behind_it(full, half) -> None:
    # a wall 0.3 m behind the box's unseen face and unknown space beyond it: no base fits
    # in the gap, none may be in the wall or in the unknown, no arm through the wall
    wall = (3.6, 0.0, 3.75, 4.0)
    g = make_grid([(0, 0, 6, 4)], ROOM_WALLS + [BOX_FOOT, wall], unknown_rects=[(3.75, 0, 6, 4)])
    pg = PlanningGrid.from_occupancy(g, robot_radius=0.3, coarse_resolution=0.1)
    p = ReconstructionParams()
    res = generate_reconstruction_tasks([ObjectObservation(1, "box", half)], FixedCompleter(full), pg, p, occupancy=g)
    check_reachable(res.tasks, pg, p)
    for t in res.tasks:
        assert t.base_x < wall[0] - p.robot_radius_m + 1e-9
        assert t.viewpoint[0] < wall[0]
        # the base's whole disc is known free
        ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        disc = np.column_stack([t.base_x + 0.3 * np.cos(ang), t.base_y + 0.3 * np.sin(ang)])
        iy, ix = g.world_to_cell(disc)
        assert np.all(g.state()[iy, ix] == FREE)


def test_a_task_names_its_views_the_viewpoint_first_each_looking_at_the_target(full, half, room) -> None:
    """The hand camera's frames of a task: the viewpoint, then neighbours turned +12 and -12 degrees about
    the target's vertical axis (same height and horizontal distance, so the same elevation), each within
    the arm's reach of the task's base and over seen-free floor."""
    p = ReconstructionParams()
    res = run([ObjectObservation(1, "box", half)], FixedCompleter(full), room)
    g, _ = room
    assert res.tasks
    for t in res.tasks:
        assert 1 <= len(t.views) <= p.views_per_task
        assert t.views[0] == t.viewpoint
        v = np.asarray(t.views)
        q = np.asarray(t.target)
        dist = np.hypot(v[:, 0] - q[0], v[:, 1] - q[1])
        assert np.allclose(dist, dist[0]) and np.allclose(v[:, 2], t.viewpoint[2]) and np.allclose(v[:, 4], t.viewpoint[4])
        assert np.allclose(np.cos(v[:, 3]), (q[0] - v[:, 0]) / dist, atol=1e-6)  # each looks at the target
        reach = np.hypot(v[:, 0] - t.base_x, v[:, 1] - t.base_y)
        assert np.all((reach >= p.arm_min_reach_m - 1e-9) & (reach <= p.arm_reach_m + 1e-9))
        iy, ix = g.world_to_cell(v[:, :2])
        assert np.all(g.state()[iy, ix] == FREE)
        turns = np.mod(v[1:, 3] - v[0, 3] + np.pi, 2 * np.pi) - np.pi
        assert set(np.round(np.degrees(turns), 6)) <= {12.0, -12.0, 6.0, -6.0}  # 6: turned back from a wall
    assert max(len(t.views) for t in res.tasks) == 3  # in the open room the neighbours are kept
    one = run([ObjectObservation(1, "box", half)], FixedCompleter(full), room, views_per_task=1)
    assert all(t.views == (t.viewpoint,) for t in one.tasks)


def test_a_neighbour_view_in_a_wall_is_turned_back_or_left_out(full, half) -> None:
    """A wall 0.35 m behind the box's unseen face: a viewpoint in the gap has a neighbour, turned 12 degrees
    about the target, inside the wall. The task tries it again at half the turn, and leaves it out when that
    fails too (the agent used to take it: an empty frame, and on a real robot an arm driven into the wall);
    every view it keeps is over seen-free floor."""
    wall = (3.65, 0.0, 3.8, 4.0)
    g = make_grid([(0, 0, 6, 4)], ROOM_WALLS + [BOX_FOOT, wall])
    pg = PlanningGrid.from_occupancy(g, robot_radius=0.3, coarse_resolution=0.1)
    obs = [ObjectObservation(1, "box", half)]

    def tasks(**kw):
        return generate_reconstruction_tasks(obs, FixedCompleter(full), pg, ReconstructionParams(**kw), occupancy=g).tasks

    retried, plain = tasks(), tasks(neighbour_retry_fraction=0.0)
    assert retried and [t.viewpoint for t in retried] == [t.viewpoint for t in plain]
    in_wall = 0
    for t in retried:
        kept = np.asarray(t.views)
        iy, ix = g.world_to_cell(kept[:, :2])
        assert np.all(g.state()[iy, ix] == FREE)
        vp = np.asarray(t.viewpoint)
        unchecked, _ = rotated_about(np.asarray(t.target), vp[:3], vp[3], neighbour_angles(3, np.radians(12.0)))
        iy, ix = g.world_to_cell(unchecked[:, :2])
        in_wall += int(np.count_nonzero(g.state()[iy, ix] == OCCUPIED))
    assert in_wall >= 1

    def turns(t) -> set[float]:
        v = np.asarray(t.views)
        return set(np.round(np.degrees(np.mod(v[1:, 3] - v[0, 3] + np.pi, 2 * np.pi) - np.pi), 6))

    assert set().union(*(turns(t) for t in retried)) == {6.0, 12.0, -12.0}  # one turned back to 6 degrees
    assert set().union(*(turns(t) for t in plain)) == {12.0, -12.0}
    assert sum(len(t.views) for t in retried) == sum(len(t.views) for t in plain) + 1


def test_neighbour_coverage_counts_what_the_neighbours_see(full, half, room) -> None:
    """With ``neighbour_coverage`` the first task (chosen by its viewpoint's own coverage, so the same one)
    counts its neighbours' frames as covered too: more score points, and the next views aim elsewhere."""
    obs = [ObjectObservation(1, "box", half)]
    alone = run(obs, FixedCompleter(full), room)
    counted = run(obs, FixedCompleter(full), room, neighbour_coverage=True)
    assert alone.tasks[0].viewpoint == counted.tasks[0].viewpoint and len(counted.tasks[0].views) > 1
    assert counted.tasks[0].score_points > alone.tasks[0].score_points
    assert counted.tasks[0].coverage > alone.tasks[0].coverage


def test_unreachable_object_gets_no_tasks(full, half) -> None:
    # everything around the object is unknown: no traversable base within arm reach
    g = make_grid([(0, 0, 1.0, 4)], ROOM_WALLS + [BOX_FOOT])
    pg = PlanningGrid.from_occupancy(g, robot_radius=0.3, coarse_resolution=0.1)
    res = generate_reconstruction_tasks([ObjectObservation(1, "box", half)], FixedCompleter(full), pg, occupancy=g)
    assert res.tasks == []
    assert res.objects[0].reason == "incomplete" and res.objects[0].n_tasks == 0
    search = res.objects[0].view_search
    assert search is not None and search.apexes > 0 and 0 < sum(search.rejected.values()) <= search.candidates
    # the cameras stand over unknown floor, or their bases would: the map, not the body, is the reason
    assert search.main_reason()[0] in ("not_over_free_floor", "no_base_cell")


def test_the_view_search_says_why_an_object_out_of_the_arms_reach_gets_no_tasks(full, half, room) -> None:
    """An arm that only reaches 3.5-4 m up sees nothing of a 0.8 m box: every candidate fails the height test
    (counted at the first test that rejects it), and the object stays incomplete."""
    res = run([ObjectObservation(1, "box", half)], FixedCompleter(full), room, arm_min_height=3.5, arm_max_height=4.0)
    a = res.objects[0]
    assert res.tasks == [] and a.reason == "incomplete"
    assert a.view_search is not None and a.view_search.candidates > 0
    assert a.view_search.rejected["arm_height"] == a.view_search.candidates
    assert a.view_search.main_reason() == ("arm_height", 1.0)
    # with the arm as it is, views come out and the search counts what it tried around them
    ok = run([ObjectObservation(1, "box", half)], FixedCompleter(full), room).objects[0]
    assert ok.n_tasks > 0 and ok.view_search.candidates > sum(ok.view_search.rejected.values())
    assert set(ok.view_search.rejected) == set(VIEW_REJECTIONS)
    # a complete object is not searched
    done = run([ObjectObservation(1, "box", full)], FixedCompleter(full), room).objects[0]
    assert done.complete and done.view_search is None


def test_coverage_is_greedy_with_score_update(full, half, room) -> None:
    p = ReconstructionParams()
    obs = ObjectObservation(1, "box", half)
    res = run([obs], FixedCompleter(full), room)
    assert len(res.tasks) >= 2
    sc = score_object(obs, FixedCompleter(full), p)
    normals = estimate_normals(sc.completed, p.normal_k)

    def vis(t):
        v = np.array([t.viewpoint])
        return visible_points(v[:, :3], v[:, 3], v[:, 4], sc.completed, normals, p)[0]

    v1, v2 = vis(res.tasks[0]), vis(res.tasks[1])
    assert res.tasks[0].coverage == pytest.approx(sc.scores[v1].sum())
    # the second task is credited only with points the first did not cover
    assert res.tasks[1].coverage == pytest.approx(sc.scores[v2 & ~v1].sum())
    assert res.tasks[1].coverage > 0
    assert res.tasks[0].coverage >= res.tasks[1].coverage
    assert res.tasks[1].coverage < sc.scores[v2].sum()  # overlapping, zeroed points are not counted


def test_views_still_on_their_way_count_as_taken(full, half, room) -> None:
    """An object re-assessed while some of its tasks are pending: their views are not proposed again,
    what they will see earns nothing, and they count toward the per-object cap."""
    p = ReconstructionParams()
    obs = ObjectObservation(1, "box", half)
    first = run([obs], FixedCompleter(full), room).tasks
    assert len(first) >= 2
    pending = np.array([first[0].viewpoint])
    again = run([ObjectObservation(1, "box", half, taken=pending)], FixedCompleter(full), room).tasks
    assert 1 <= len(again) <= p.max_tasks_per_object - 1
    assert all(t.viewpoint != first[0].viewpoint for t in again)
    sc = score_object(obs, FixedCompleter(full), p)
    normals = estimate_normals(sc.completed, p.normal_k)
    seen = visible_points(pending[:, :3], pending[:, 3], pending[:, 4], sc.completed, normals, p)[0]
    v = np.array([again[0].viewpoint])
    mine = visible_points(v[:, :3], v[:, 3], v[:, 4], sc.completed, normals, p)[0]
    assert again[0].coverage == pytest.approx(sc.scores[mine & ~seen].sum())  # credited only beyond it
    all_pending = np.array([t.viewpoint for t in first] + [first[0].viewpoint] * (3 - len(first)))
    assert run([ObjectObservation(1, "box", half, taken=all_pending)], FixedCompleter(full), room).tasks == []


def test_a_view_seen_through_by_later_scans_would_see_too_little(full, half, room) -> None:
    """``view_coverage`` weighs a pending view against the scan as it is now: the first view chosen for the
    half-seen box sees its missing side (every frame of it counted); a view of the seen side sees nothing
    missing; once the whole box is scanned (by anyone), the first view covers less than the search asks of a
    new one (``coverage_floor``): a view the mission can withdraw (``recon_check_pending``)."""
    p = ReconstructionParams()
    first = run([ObjectObservation(1, "box", half)], FixedCompleter(full), room).tasks[0]
    seen_side = np.array([[1.9, 2.0, 0.6, 0.0, -0.2]])  # west of the box, looking east at its scanned face
    views = [np.array(first.views), seen_side]
    obs = ObjectObservation(1, "box", half)
    sc = score_object(obs, FixedCompleter(full), p)
    cover = view_coverage(obs, sc, views, p)
    frames = np.array(first.views)
    normals = estimate_normals(sc.completed, p.normal_k)
    union = visible_points(frames[:, :3], frames[:, 3], frames[:, 4], sc.completed, normals, p).any(axis=0)
    assert cover[0] == pytest.approx(sc.scores[union].sum())
    assert cover[0] >= first.coverage > coverage_floor(sc, p)  # its neighbour frames add to the viewpoint's
    assert cover[1] < coverage_floor(sc, p)
    done = ObjectObservation(1, "box", full)
    sc_done = score_object(done, FixedCompleter(full), p)
    assert view_coverage(done, sc_done, views, p)[0] < coverage_floor(sc_done, p)
    assert view_coverage(obs, sc, [], p).shape == (0,)
    with pytest.raises(ValueError, match="at least one frame"):
        view_coverage(obs, sc, [np.zeros((0, 5))], p)


def test_history_blocks_the_neighbourhood_after_three_useless_scans(full, half, room) -> None:
    obs = ObjectObservation(1, "box", half)
    first = run([obs], FixedCompleter(full), room).tasks[0]
    h = ViewpointHistory()
    for _ in range(3):
        h.record(1, first.viewpoint, 0.5, 0.5)
    g, pg = room
    res = generate_reconstruction_tasks([obs], FixedCompleter(full), pg, ReconstructionParams(), h, g)
    assert res.tasks
    vps = np.array([t.viewpoint for t in res.tasks])
    assert not h.is_blocked(1, vps).any()
    assert res.tasks[0].viewpoint != first.viewpoint
    # give up on the object entirely
    h2 = ViewpointHistory(give_up_after=2)
    h2.record(1, (0, 0, 1, 0, 0), 0.5, 0.5)
    h2.record(1, (5, 3, 1, 0, 0), 0.5, 0.5)
    res2 = generate_reconstruction_tasks([obs], FixedCompleter(full), pg, ReconstructionParams(), h2, g)
    assert res2.tasks == [] and res2.objects[0].reason == "given_up"


def test_deterministic(full, half, room) -> None:
    objs = [ObjectObservation(2, "box", half), ObjectObservation(1, "box", half[::2])]
    a = run(objs, FixedCompleter(full), room)
    b = run(objs, FixedCompleter(full), room)
    assert a == b and a.tasks


def test_scan_reference_sees_a_narrow_hole_the_samples_hide() -> None:
    """A scan missing an 8 cm strip of one face: against the 2048 samples P the dead band (three
    times P's spacing, ~5 cm) swallows the strip; against the dense scan it stays ~2 cm and the
    strip scores (why the thorough profile scores against the scan)."""
    full = box_surface(BOX_LO, BOX_HI, 6000)
    dense = box_surface(BOX_LO, BOX_HI, 40000, seed=2)
    strip = lambda pts: (pts[:, 0] > BOX_HI[0] - 1e-9) & (np.abs(pts[:, 2] - 0.4) < 0.04)  # noqa: E731
    obs = ObjectObservation(1, "box", dense[~strip(dense)])
    by_samples = score_object(obs, FixedCompleter(full), ReconstructionParams())
    by_scan = score_object(obs, FixedCompleter(full), ReconstructionParams(score_reference="scan",
                                                                           observed_tol_factor=2.0))
    assert not isinstance(by_samples, str) and not isinstance(by_scan, str)
    assert np.array_equal(by_samples.completed, by_scan.completed)
    c = by_scan.completed
    hole = strip(c)
    assert hole.sum() > 20
    assert by_samples.dead_band > 0.04 and np.mean(by_samples.scores[hole] > 0) < 0.35
    assert by_scan.dead_band == pytest.approx(0.02)
    assert np.mean(by_scan.scores[hole] > 0) > 0.45 and by_scan.completeness < by_samples.completeness
    # elsewhere the dense scan is as observed as before
    assert by_scan.scores[~hole & (c[:, 0] < BOX_HI[0] - 0.1)].max() == 0.0


def slab_surface(lo, hi, n: int, seed: int = 3) -> np.ndarray:
    """Uniform samples on all six faces of a box (a raised slab: its underside is exposed)."""
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    s = hi - lo
    areas = np.array([s[1] * s[2], s[1] * s[2], s[0] * s[2], s[0] * s[2], s[0] * s[1], s[0] * s[1]])
    face = rng.choice(6, size=n, p=areas / areas.sum())
    pts = lo + rng.random((n, 3)) * s
    pts[face == 0, 0], pts[face == 1, 0] = lo[0], hi[0]
    pts[face == 2, 1], pts[face == 3, 1] = lo[1], hi[1]
    pts[face == 4, 2], pts[face == 5, 2] = hi[2], lo[2]
    return pts


def test_the_underside_of_a_counter_is_seen_from_a_low_camera() -> None:
    """A counter top 0.80-0.95 m high with its underside unseen: the optic cone around the downward
    normal puts cameras 0.2-0.3 m above the floor, held at the arm's low limit of 0.1 m (a Fetch arm
    reaches the floor), looking up at the underside; with the old 0.3 m limit only grazing views from
    outside the counter remain."""
    lo, hi = (2.6, 1.7, 0.80), (3.4, 2.3, 0.95)
    full = slab_surface(lo, hi, 6000)
    seen = full[full[:, 2] > lo[2] + 1e-9]
    g = make_grid([(0, 0, 6, 4)], ROOM_WALLS + [(lo[0], lo[1], hi[0], hi[1])])
    pg = PlanningGrid.from_occupancy(g, robot_radius=0.3, coarse_resolution=0.1)
    obs = [ObjectObservation(1, "counter", seen)]

    def underside_tasks(p: ReconstructionParams) -> list:
        res = generate_reconstruction_tasks(obs, FixedCompleter(full), pg, p, occupancy=g)
        return [t for t in res.tasks if t.target[2] < lo[2] + 0.01]

    p = ReconstructionParams(completeness_test="coverage")
    assert p.arm_min_height == pytest.approx(0.1)
    low = underside_tasks(p)
    check_reachable(low, pg, p)
    steep = [t for t in low if t.viewpoint[2] < 0.3 and t.viewpoint[4] > np.radians(55)]
    assert steep and all(t.score_points > 100 for t in steep)
    high = underside_tasks(replace(p, arm_min_height=0.3))
    assert all(t.viewpoint[2] >= 0.3 and t.viewpoint[4] < np.radians(60) for t in high)


def slab_normals(pts: np.ndarray, lo, hi) -> np.ndarray:
    """Outward normals of points on a box's faces (what the map's camera-facing normals are there)."""
    d = np.abs(np.concatenate([pts - np.asarray(lo), np.asarray(hi) - pts], axis=1))
    face = np.argmin(d, axis=1)
    n = np.zeros_like(pts)
    n[np.arange(len(pts)), face % 3] = np.where(face < 3, -1.0, 1.0)
    return n


def test_a_camera_inside_a_seen_solid_is_behind_its_surface() -> None:
    """A mattress 0.4 m thick seen from its sides and top: its middle is 0.2 m from every face, farther than
    the 0.1 m clearance from C, yet inside; the observed camera-facing normals tell."""
    lo, hi = (1.0, 1.0, 0.12), (3.0, 2.5, 0.52)
    seen = box_surface(lo, hi, 6000)
    normals = slab_normals(seen, lo, hi)
    cams = np.array([
        [2.0, 1.75, 0.32],  # the middle of the solid
        [1.1, 1.75, 0.32],  # 10 cm in from a side face
        [2.0, 1.75, 0.90],  # above the top
        [0.7, 1.75, 0.30],  # beside it
        [2.0, 1.75, 0.05],  # under the frame: nothing seen within reach of the test
        [2.0, 1.75, 3.00],  # far above
    ])
    inside = behind_observed_surface(cams, seen, normals, radius=0.3)
    assert inside.tolist() == [True, True, False, False, False, False]
    assert not behind_observed_surface(cams, seen, normals, radius=0.0).any()  # radius 0 disables it
    assert not behind_observed_surface(cams, np.zeros((0, 3)), np.zeros((0, 3)), radius=0.3).any()


def test_no_viewpoint_behind_the_wall_an_object_stands_against() -> None:
    """A cabinet against the north wall (y = 4, 0.1 m thick), seen from the front: the optic cones of its
    top and back put cameras beyond the wall, over cells the 2D map holds as the wall's face (occupied,
    within the object's margin) or unknown (behind it). The arm only holds the camera over seen-free
    floor or over the object itself."""
    lo, hi = (2.4, 3.4, 0.0), (3.6, 4.0, 0.9)
    full = box_surface(lo, hi, 6000)
    seen = full[full[:, 1] < lo[1] + 1e-9]
    g = make_grid([(0, 0, 6, 4)], ROOM_WALLS + [(lo[0], lo[1], hi[0], hi[1])])
    pg = PlanningGrid.from_occupancy(g, robot_radius=0.3, coarse_resolution=0.1)
    obs = [ObjectObservation(1, "cabinet", seen, slab_normals(seen, lo, hi))]
    res = generate_reconstruction_tasks(obs, FixedCompleter(full), pg,
                                        ReconstructionParams(completeness_test="coverage"), occupancy=g)
    assert res.tasks
    assert all(t.viewpoint[1] < 4.0 for t in res.tasks)
    over = [t for t in res.tasks if lo[0] <= t.viewpoint[0] <= hi[0] and t.viewpoint[1] >= lo[1]]
    assert all(t.viewpoint[2] > hi[2] for t in over)  # over the cabinet only above its top


def test_scan_normals_turn_a_thin_tops_underside_down() -> None:
    """A 4 cm table top seen from above and the sides: away from C's centroid, half the underside's
    normals point up (the two faces share their PCA neighbourhoods), so tasks look down on the top; the
    scan's camera-facing normals orient it (the unseen underside points away from the seen top) and
    every task looks up at it from below."""
    lo, hi = (2.6, 1.7, 0.71), (3.4, 2.3, 0.75)
    full = slab_surface(lo, hi, 6000)
    dense = slab_surface(lo, hi, 30000, seed=4)
    seen = dense[dense[:, 2] > lo[2] + 1e-9]
    g = make_grid([(0, 0, 6, 4)], ROOM_WALLS + [(lo[0], lo[1], hi[0], hi[1])])
    pg = PlanningGrid.from_occupancy(g, robot_radius=0.3, coarse_resolution=0.1)
    obs = [ObjectObservation(1, "table", seen, slab_normals(seen, lo, hi))]
    p = ReconstructionParams(completeness_test="coverage", score_reference="scan", observed_tol_factor=2.0)
    sc = score_object(obs[0], FixedCompleter(full), p)
    assert not isinstance(sc, str)
    c = sc.completed
    bottom = c[:, 2] < lo[2] + 1e-6
    plain = estimate_normals(c, p.normal_k)
    oriented = orient_normals_by_scan(c, plain, sc.raw <= sc.dead_band, seen, slab_normals(seen, lo, hi))
    top = c[:, 2] > hi[2] - 1e-6
    down, up = np.mean(oriented[bottom, 2] < 0.0), np.mean(oriented[top, 2] > 0.0)
    assert down > 0.8 and up > 0.95
    # the centroid rule gets many of them wrong, on the seen top too
    assert np.mean(plain[bottom, 2] < 0.0) < down - 0.1 and np.mean(plain[top, 2] > 0.0) < 0.85

    by_scan = generate_reconstruction_tasks(obs, FixedCompleter(full), pg, replace(p, normal_orientation="scan"),
                                            occupancy=g).tasks
    assert by_scan
    check_reachable(by_scan, pg, p)
    assert all(t.viewpoint[4] > np.radians(30) and t.viewpoint[2] < lo[2] for t in by_scan)  # from below
    by_centroid = generate_reconstruction_tasks(obs, FixedCompleter(full), pg, p, occupancy=g).tasks
    assert any(t.viewpoint[4] < 0 for t in by_centroid)  # some look down at a top they take for the underside
    assert sum(t.score_points for t in by_scan) > sum(t.score_points for t in by_centroid)


def test_the_center_plans_with_the_simulated_arm_limits() -> None:
    """Tasks the center plans must be what the simulated arm can hold (it clamps the rest)."""
    from sim_agents.params import BodySpec

    p, body = ReconstructionParams(), BodySpec()
    assert (p.arm_min_height, p.arm_max_height, p.arm_reach_m) == (
        body.arm_min_height, body.arm_max_height, body.arm_reach_m)


def test_params_validation() -> None:
    with pytest.raises(ValueError, match="score_reference"):
        ReconstructionParams(score_reference="everything")
    with pytest.raises(ValueError, match="normal_orientation"):
        ReconstructionParams(normal_orientation="outward")
    with pytest.raises(ValueError):
        ReconstructionParams(tau=0.0)
    with pytest.raises(ValueError):
        ReconstructionParams(cone_distances_m=(3.5,))  # beyond the doubled range (3.0)
    with pytest.raises(ValueError):
        ReconstructionParams(arm_min_height=1.5)
    with pytest.raises(ValueError):
        ReconstructionParams(cone_half_angle_deg=95)
    for bad in ({"views_per_task": 0}, {"views_per_task": 17}, {"view_spread_deg": 0.0},
                {"view_spread_deg": float("nan")}, {"neighbour_retry_fraction": 1.0}):
        with pytest.raises(ValueError, match="views_per_task|view_spread_deg|neighbour_retry_fraction"):
            ReconstructionParams(**bad)
    assert ReconstructionParams().apex_range_m == pytest.approx(3.0)


# ---------------------------------------------------------------- two-room scene
def _partial(scene, inst: int, eye) -> np.ndarray:
    """Ground-truth samples of ``inst`` visible from ``eye`` (open3d ray casting)."""
    import open3d as o3d

    pts = np.asarray(scene.gt_samples[inst], dtype=np.float64)
    eye = np.asarray(eye, dtype=np.float64)
    d = pts - eye
    dist = np.linalg.norm(d, axis=1)
    rays = np.hstack([np.broadcast_to(eye, pts.shape), d / dist[:, None]]).astype(np.float32)
    hit = scene.raycasting_scene().cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
    return pts[hit >= dist - 0.02]


def _occupancy_from_scene(scene) -> OccupancyGrid:
    gt = scene.ground_truth()
    g = OccupancyGrid(resolution=RES, extent_m=16.0, center_xy=(4.0, 2.5))
    h, w = g.shape
    c = cell_centres(g).reshape(-1, 2)
    ij = gt.world_to_cell(c)
    ok = gt.in_grid(ij)
    st = np.full(c.shape[0], UNKNOWN, dtype=np.int8)
    st[ok & gt.free[np.clip(ij[:, 0], 0, gt.shape[0] - 1), np.clip(ij[:, 1], 0, gt.shape[1] - 1)]] = FREE
    st[ok & gt.occupied[np.clip(ij[:, 0], 0, gt.shape[0] - 1), np.clip(ij[:, 1], 0, gt.shape[1] - 1)]] = OCCUPIED
    g.set_states(st.reshape(h, w))
    return g


def test_two_room_scene_bases_are_collision_free() -> None:
    scenes = pytest.importorskip("sim_agents.scenes")
    scene = scenes.two_room_scene(samples_per_object=4000)
    g = _occupancy_from_scene(scene)
    pg = PlanningGrid.from_occupancy(g, robot_radius=0.3, coarse_resolution=0.1)
    table_seen = _partial(scene, 1, (0.8, 2.5, 1.2))
    objs = [
        ObjectObservation(1, "table", table_seen[table_seen[:, 0] < 1.9]),  # west half only
        ObjectObservation(3, "shelf", _partial(scene, 3, (4.6, 1.6, 1.2))),  # from the west-north
    ]

    class SceneCompleter:
        def complete(self, points: np.ndarray) -> np.ndarray:
            # pick the object whose ground truth is nearest to the input's centroid
            c = points.mean(axis=0)
            inst = min((1, 3), key=lambda i: np.linalg.norm(scene.gt_samples[i].mean(axis=0) - c))
            return np.asarray(scene.gt_samples[inst], dtype=np.float64)

    p = ReconstructionParams()
    res = generate_reconstruction_tasks(objs, SceneCompleter(), pg, p, occupancy=g)
    by = {a.instance: a for a in res.objects}
    assert not by[1].complete and by[1].n_tasks >= 1
    check_reachable(res.tasks, pg, p)
    bases = np.array([[t.base_x, t.base_y] for t in res.tasks])
    assert scene.ground_truth().is_collision_free(bases).all()
    table = [t for t in res.tasks if t.instance == 1]
    # the table's unseen east side (x > 2.0) is what the first table task targets
    assert table[0].target[0] > 2.0
    shelf = [t for t in res.tasks if t.instance == 3]
    for t in shelf:  # the shelf stands against the south wall: cameras stay in the room
        assert t.viewpoint[1] > 0.2 and t.base_y > 0.5
