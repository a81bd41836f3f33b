"""Frontiers, farthest-point sampling and exploration task generation (paper 4.1)."""

from __future__ import annotations

import numpy as np
import pytest

from center.generation import (
    ExplorationParams,
    extract_frontier_cells,
    farthest_point_sampling,
    generate_exploration_tasks,
)
from center.generation.exploration import _ViewGains
from center.mapping import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from center.planning import PlanningGrid
from tests.center.grids import cell_centres, rect_grid, rect_mask

RES = 0.05


def make_grid(width: float, height: float, free_rects, wall_rects, unknown_rects=()) -> OccupancyGrid:
    """World [0,width]x[0,height]; rects (x0, y0, x1, y1) painted free, then walls, then unknown."""
    return rect_grid(width, height, free_rects, wall_rects, unknown_rects, margin_m=8.0, resolution_m=RES)


def half_known_room() -> OccupancyGrid:
    """Room [0,8]x[0,4]; only x < 4 is known (free + the walls there); x >= 4 unknown."""
    t = 0.1
    walls = [(-t, -t, 4, 0), (-t, 4, 4, 4 + t), (-t, 0, 0, 4)]
    return make_grid(8, 4, [(0, 0, 4, 4)], walls)


def closed_room() -> OccupancyGrid:
    t = 0.1
    walls = [(-t, -t, 6 + t, 0), (-t, 4, 6 + t, 4 + t), (-t, 0, 0, 4), (6, 0, 6 + t, 4)]
    return make_grid(6, 4, [(0, 0, 6, 4)], walls)


def run(grid, robots, params=None, blocked=None):
    p = params or ExplorationParams()
    pg = PlanningGrid.from_occupancy(grid, robot_radius=p.robot_radius_m, coarse_resolution=p.coarse_resolution_m)
    return generate_exploration_tasks(grid, pg, np.asarray(robots, dtype=float), p, blocked=blocked), pg


# ---------------------------------------------------------------- frontiers
def test_frontier_cells_on_half_known_room() -> None:
    cells = extract_frontier_cells(half_known_room(), 0.3)
    assert cells.shape[0] > 0
    # the boundary column: the last free column before x=4
    assert np.allclose(cells[:, 0], 4.0 - RES / 2)
    assert cells[:, 1].min() < 0.1 and cells[:, 1].max() > 3.9
    assert cells.shape[0] == pytest.approx(4.0 / RES, abs=2)


def test_walls_and_speckles_are_not_frontiers() -> None:
    g = closed_room()
    assert extract_frontier_cells(g, 0.3).shape[0] == 0
    # a single unobserved cell inside free space: ring of 8 frontier cells, dropped as too short
    iy, ix = g.world_to_cell(np.array([3.0, 2.0]))
    g.logodds[iy, ix] = 0.0
    assert extract_frontier_cells(g, 0.3).shape[0] == 0
    assert extract_frontier_cells(g, 0.0).shape[0] == 8


def furniture_specks(g: OccupancyGrid, x0: float, y0: float, n: int = 12) -> None:
    """Paint an n x n cell patch like a mapped bed: occupied cells with unknown specks and free gaps."""
    iy0, ix0 = g.world_to_cell(np.array([x0, y0]))
    rng = np.random.default_rng(3)
    st = rng.choice([FREE, OCCUPIED, OCCUPIED, UNKNOWN], size=(n, n)).astype(np.int8)
    st[0, :] = st[-1, :] = st[:, 0] = st[:, -1] = OCCUPIED  # the lidar sees its sides
    st[2:5, 3] = UNKNOWN  # a longer speck
    win = g.state()
    win[iy0 : iy0 + n, ix0 : ix0 + n] = st
    g.set_states(win)


def test_small_unknown_pockets_in_furniture_make_no_frontier() -> None:
    g = closed_room()
    furniture_specks(g, 2.0, 1.0)
    assert extract_frontier_cells(g, 0.0).shape[0] > 0  # every speck's free neighbours
    assert extract_frontier_cells(g, 0.0, min_unknown_m2=0.1).shape[0] == 0
    # a real unexplored area next to the furniture stays a frontier
    iy, ix = g.world_to_cell(np.array([[4.5, 2.5]]))
    st = g.state()
    st[int(iy[0]) - 10 : int(iy[0]) + 10, int(ix[0]) - 10 : int(ix[0]) + 10] = UNKNOWN  # 1 m x 1 m
    g.set_states(st)
    cells = extract_frontier_cells(g, 0.3, min_unknown_m2=0.1)
    assert cells.shape[0] > 0
    assert np.all(np.abs(cells - [4.5, 2.5]).max(axis=1) < 0.6)
    # unknown beyond the known window's edge is never a pocket, however few cells of it lie inside
    assert extract_frontier_cells(half_known_room(), 0.3, min_unknown_m2=100.0).shape[0] > 0
    with pytest.raises(ValueError, match="frontier_min_unknown_m2"):
        ExplorationParams(frontier_min_unknown_m2=-0.1)


def test_fps_spacing_and_coverage() -> None:
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 10, size=(2000, 2))
    idx = farthest_point_sampling(pts, 0.8, start_xy=np.array([5.0, 5.0]))
    sel = pts[idx]
    d = np.linalg.norm(sel[:, None] - sel[None], axis=-1)
    assert np.all(d[np.triu_indices(len(sel), 1)] >= 0.8)
    cover = np.linalg.norm(pts[:, None] - sel[None], axis=-1).min(axis=1)
    assert cover.max() < 0.8
    assert np.argmin(np.linalg.norm(pts - 5.0, axis=1)) == idx[0]
    assert np.array_equal(idx, farthest_point_sampling(pts, 0.8, start_xy=np.array([5.0, 5.0])))


# ---------------------------------------------------------------- generation
def test_half_known_room_tasks_face_frontier() -> None:
    res, _ = run(half_known_room(), [[1.0, 2.0]])
    assert len(res.tasks) >= 1
    # frontier points are spaced along x = 4 with the configured spacing
    fp = res.frontier_points
    assert np.allclose(fp[:, 0], 4.0 - RES / 2)
    assert np.all(np.diff(np.sort(fp[:, 1])) >= 0.8 - 1e-9)
    for t in res.tasks:
        assert abs(t.theta) < np.deg2rad(60)  # looking toward +x, at the unknown half
        assert t.covered.shape[1] == 2 and t.covered.shape[0] >= 1


@pytest.mark.parametrize("strict", [False, True])
def test_greedy_covers_each_frontier_once_within_fov_and_range(strict: bool) -> None:
    p = ExplorationParams(max_tasks=20, strict_suppression=strict)
    res, _ = run(half_known_room(), [[1.0, 2.0]], p)
    if not strict:
        assert res.frontier_covered.all()  # a whole room edge is covered in one round
    seen = np.concatenate([t.covered_index for t in res.tasks])
    assert seen.size == np.unique(seen).size  # each frontier covered once
    assert np.array_equal(np.sort(seen), np.flatnonzero(res.frontier_covered))
    half = np.deg2rad(p.fov_deg) / 2
    for t in res.tasks:
        v = t.covered - np.array([t.x, t.y])
        d = np.linalg.norm(v, axis=1)
        assert np.all((d >= p.min_view_dist_m) & (d <= p.max_view_dist_m))
        rel = (np.arctan2(v[:, 1], v[:, 0]) - t.theta + np.pi) % (2 * np.pi) - np.pi
        assert np.all(np.abs(rel) <= half + 1e-6)
        assert np.array_equal(res.frontier_points[t.covered_index], t.covered)
    # selection values are non-increasing in selection order (greedy best-first; a view's gain only
    # shrinks as other views cover its points)
    s = [t.score + p.w_gain * t.gain for t in res.tasks]
    assert all(a >= b - 1e-12 for a, b in zip(s, s[1:], strict=False))


def test_heading_slack_keeps_every_covered_point_in_view() -> None:
    from center.generation.exploration import heading_slack

    p = ExplorationParams(max_tasks=20)
    res, _ = run(half_known_room(), [[1.0, 2.0]], p)
    half = np.deg2rad(p.fov_deg) / 2
    slacks = []
    for t in res.tasks:
        slack = heading_slack(np.array([t.x, t.y]), t.theta, t.covered, half)
        v = t.covered - np.array([t.x, t.y])
        for turn in (-slack, slack):  # at either edge of the range every point is still in view
            rel = (np.arctan2(v[:, 1], v[:, 0]) - (t.theta + turn) + np.pi) % (2 * np.pi) - np.pi
            assert np.all(np.abs(rel) <= half + 1e-9)
        slacks.append(slack)
    assert max(slacks) > 0.0  # some view's points leave room
    # by hand: points at +-10 deg of the heading, a 29 deg half field: 19 deg either way
    pts = np.array([[np.cos(a), np.sin(a)] for a in np.deg2rad([-10.0, 4.0, 10.0])])
    assert heading_slack(np.zeros(2), 0.0, pts, np.deg2rad(29.0)) == pytest.approx(np.deg2rad(19.0))
    assert heading_slack(np.zeros(2), 0.0, pts, np.deg2rad(8.0)) == 0.0  # the points fill the field
    assert heading_slack(np.zeros(2), 0.0, np.zeros((0, 2)), 1.0) == 0.0


def test_max_tasks_respected() -> None:
    res, _ = run(half_known_room(), [[1.0, 2.0]], ExplorationParams(max_tasks=1))
    assert len(res.tasks) == 1


def test_score_prefers_near_robot_far_from_walls() -> None:
    """The maximised score is d_f - d_r (paper's intent), not the literal d_r - d_f."""
    robot = np.array([2.5, 2.0])
    res, pg = run(half_known_room(), [robot])
    best = res.tasks[0]
    assert best.score == pytest.approx(res.scores.max())
    assert np.hypot(best.x - robot[0], best.y - robot[1]) < 0.3  # the robot's own spot sees the frontier
    # the literal paper formula, maximised, would send the robot far away to hug a wall
    d_r = pg.distances(robot[None], res.candidates)[0]
    cells = pg.world_to_cell(res.candidates)
    d_f = pg.unfree_distance[cells]
    literal = d_r - d_f
    far = res.candidates[np.argmax(literal)]
    assert np.hypot(*(far - robot)) > 1.5
    # and among candidates, high score correlates with low travel distance
    assert np.corrcoef(res.scores, d_r)[0, 1] < -0.5


def test_viewpoint_behind_wall_is_never_a_candidate() -> None:
    """Room A [0,4]x[0,3] opens to unknown at x=4; room C [0,4]x[3.1,6] is reachable via a
    door at x in [0,1] but its closed wall hides A's frontier."""
    t = 0.1
    walls = [
        (-t, -t, 4, 0),
        (1.0, 3.0, 4 + t, 3.1),  # wall between A and C with a door at x in [0, 1]
        (-t, 0, 0, 6),
        (-t, 6, 4 + t, 6 + t),
        (4, 3.0, 4 + t, 6),  # C's right wall is closed
    ]
    g = make_grid(8, 6, [(0, 0, 4, 6)], walls)
    res, pg = run(g, [[0.5, 4.5]], ExplorationParams(max_tasks=20))
    # room C is reachable and within viewing range of A's frontier: only the wall excludes it
    c_pt = np.array([[3.4, 3.6]])
    assert np.isfinite(pg.distances(np.array([[0.5, 4.5]]), c_pt)[0, 0])
    assert np.linalg.norm(res.frontier_points - c_pt, axis=1).min() < 3.0
    assert len(res.tasks) >= 1
    assert res.candidates.shape[0] > 0
    assert np.all(res.candidates[:, 1] < 3.0)  # nothing in room C
    for tk in res.tasks:
        assert tk.y < 3.0


def test_no_tasks_when_fully_explored() -> None:
    res, _ = run(closed_room(), [[2.0, 2.0]])
    assert res.tasks == []
    assert res.frontier_points.shape == (0, 2)


def test_blocked_regions_remove_frontiers() -> None:
    g = half_known_room()
    res, _ = run(g, [[1.0, 2.0]], blocked=[(4.0, 2.0, 2.5)])
    assert res.tasks == [] and res.frontier_points.shape[0] == 0
    part, _ = run(g, [[1.0, 2.0]], blocked=[(4.0, 0.0, 2.0)])
    assert part.frontier_points.shape[0] > 0
    assert np.all(np.hypot(part.frontier_points[:, 0] - 4.0, part.frontier_points[:, 1]) > 2.0)


def test_a_region_filter_keeps_only_its_frontier_and_still_finds_tasks_for_it() -> None:
    """A region mission (NBO x4) must get tasks for the frontier in its region even when the best
    viewpoints of the whole map look elsewhere: the cells are filtered before the viewpoints are chosen."""
    g = half_known_room()
    p = ExplorationParams(max_tasks=1, w_gain=0.0)  # the paper's score: the nearest view, in the upper half
    pg = PlanningGrid.from_occupancy(g, robot_radius=p.robot_radius_m, coarse_resolution=p.coarse_resolution_m)
    robot = np.array([[3.0, 3.5]])
    whole = generate_exploration_tasks(g, pg, robot, p)
    assert whole.tasks and np.any(whole.tasks[0].covered[:, 1] > 2.0)
    low = generate_exploration_tasks(g, pg, robot, p, keep=lambda xy: xy[:, 1] < 1.5)
    assert low.frontier_points.shape[0] > 0 and np.all(low.frontier_points[:, 1] < 1.5)
    assert low.tasks and np.all(low.tasks[0].covered[:, 1] < 1.5)
    assert generate_exploration_tasks(g, pg, robot, p, keep=lambda xy: xy[:, 0] > 100).tasks == []


def test_unreachable_frontier_gives_no_tasks() -> None:
    # known free pocket with a frontier, sealed off from the robot's room
    t = 0.1
    walls = [(-t, -t, 8, 0), (-t, 4, 8, 4 + t), (-t, 0, 0, 4), (3.9, 0, 4.1, 4), (8, 0, 8 + t, 1.5), (8, 2.5, 8 + t, 4)]
    g = make_grid(8, 4, [(0, 0, 8, 4)], walls)  # gap in the right wall at y in [1.5, 2.5] -> frontier
    reachable, _ = run(g, [[6.0, 2.0]])
    assert len(reachable.tasks) >= 1
    res, _ = run(g, [[1.0, 2.0]])
    assert res.frontier_points.shape[0] > 0 and res.tasks == []


# ---------------------------------------------------------------- view gain
def test_view_gains_sum_depth_weights_within_the_field_of_view() -> None:
    cand = np.array([[0.0, 0.0], [5.0, 5.0]])
    pts = np.array([[1.0, 0.0], [2.0, 0.2], [0.0, -3.0]])
    visible = np.array([[True, True, True], [False, False, False]])
    fov = np.deg2rad(58.0)
    gains = _ViewGains.build(cand, pts, visible, fov, 5.0)
    g = gains.gains(np.ones(3, dtype=bool))
    # the two points ahead fit one heading (weights 0.8 and ~0.6); the one at -90 degrees does not join them
    assert g[0] == pytest.approx(0.8 + (5.0 - np.hypot(2.0, 0.2)) / 5.0, abs=1e-9)
    assert g[1] == 0.0
    # covered points count no more; a point past the gain range weighs nothing
    g2 = gains.gains(np.array([False, True, True]))
    assert g2[0] == pytest.approx((5.0 - np.hypot(2.0, 0.2)) / 5.0, abs=1e-9)
    assert [gains.gain_of(k, np.array([False, True, True])) for k in (0, 1)] == g2.tolist()
    assert _ViewGains.build(cand, pts, visible, fov, 0.5).gains(np.ones(3, dtype=bool))[0] == 0.0


def test_gain_weight_takes_fewer_deeper_views_of_the_same_frontier() -> None:
    """Without gain the nearest view wins: at the range limit, one frontier point per view. With it,
    fewer views cover the whole frontier, each seeing several points from closer."""
    g = half_known_room()
    plain, _ = run(g, [[0.5, 2.0]], ExplorationParams(w_gain=0.0))
    gain, _ = run(g, [[0.5, 2.0]], ExplorationParams(w_gain=1.0))
    assert ExplorationParams().w_gain > 0  # the default weighs gain
    assert plain.frontier_covered.all() and gain.frontier_covered.all()
    assert len(gain.tasks) < len(plain.tasks)
    first_plain, first_gain = plain.tasks[0], gain.tasks[0]
    assert len(first_gain.covered) > len(first_plain.covered)

    def mean_dist(t):
        return float(np.hypot(t.covered[:, 0] - t.x, t.covered[:, 1] - t.y).mean())

    assert mean_dist(first_gain) < mean_dist(first_plain)
    with pytest.raises(ValueError, match="w_gain"):
        ExplorationParams(w_gain=-1.0)
    with pytest.raises(ValueError, match="gain_range_m"):
        ExplorationParams(gain_range_m=0.0)


def test_deterministic() -> None:
    g = half_known_room()
    a, _ = run(g, [[1.0, 2.0], [2.0, 1.0]])
    b, _ = run(g.copy(), [[1.0, 2.0], [2.0, 1.0]])
    assert np.array_equal(a.frontier_points, b.frontier_points)
    assert np.array_equal(a.candidates, b.candidates) and np.array_equal(a.scores, b.scores)
    assert [(t.x, t.y, t.theta, t.score) for t in a.tasks] == [(t.x, t.y, t.theta, t.score) for t in b.tasks]


def test_params_validate() -> None:
    with pytest.raises(ValueError, match="min_view_dist_m"):
        ExplorationParams(min_view_dist_m=4.0, max_view_dist_m=3.0)
    with pytest.raises(ValueError, match="frontier_spacing_m"):
        ExplorationParams(frontier_spacing_m=0.0)
    with pytest.raises(ValueError):
        ExplorationParams(w_r=-1.0)



def test_a_frontier_up_a_bent_corridor_gets_a_view_only_when_corners_may_be_cut() -> None:
    """A room reached by a 45 degree corridor 0.7 m wide, whose planning cells touch only at corners: the
    strict planner leaves its frontier to no one; with ``cut_corners`` a view goes up the corridor."""
    g = OccupancyGrid(resolution=RES, extent_m=20.0, center_xy=(5.0, 5.0))
    c = cell_centres(g)
    x, y = c[..., 0], c[..., 1]
    st = np.full(g.shape, UNKNOWN, dtype=np.int8)
    inside = (x > 0) & (x < 10) & (y > 0) & (y < 10)
    st[(x > -0.5) & (x < 10.5) & (y > -0.5) & (y < 10.5)] = OCCUPIED  # walls all round
    st[inside & (np.abs(y - x) <= 0.35 * np.sqrt(2))] = FREE  # the corridor
    st[(x > 0) & (x < 2) & (y > 0) & (y < 2)] = FREE  # the robot's room
    st[(x > 6) & (x < 10) & (y > 6) & (y < 10)] = FREE  # the far room, known up to x = 10 ...
    st[(x > 9) & (x < 10) & (y > 6) & (y < 10)] = UNKNOWN  # ... but its last metre
    g.set_states(st)
    robot = np.array([[1.0, 1.0]])
    p = ExplorationParams()
    strict = PlanningGrid.from_occupancy(g, robot_radius=0.3)
    cut = PlanningGrid.from_occupancy(g, robot_radius=0.3, cut_corners=True)
    assert generate_exploration_tasks(g, strict, robot, p).tasks == []
    tasks = generate_exploration_tasks(g, cut, robot, p).tasks
    assert tasks and all(t.x > 5.5 and t.y > 5.5 for t in tasks)
    assert cut.route(robot[0], np.array([tasks[0].x, tasks[0].y])) is not None


def test_given_targets_are_covered_like_frontier_cells_and_blocked_ones_are_not() -> None:
    """A closed room has no frontier; cells beside an obstacle no camera saw, given as targets, get a
    view that faces them within range, and the discs the center gave up on remove them as they do frontiers."""
    g = closed_room()
    centres = cell_centres(g)
    extra = centres[rect_mask(centres, (5.85, 0.5, 5.95, 3.5)) & (g.state() == FREE)]  # along the far wall
    assert len(extra) > 20
    p = ExplorationParams()
    pg = PlanningGrid.from_occupancy(g, robot_radius=p.robot_radius_m, coarse_resolution=p.coarse_resolution_m)
    res = generate_exploration_tasks(g, pg, np.array([[1.0, 2.0]]), p, targets=extra)
    assert res.tasks and res.frontier_points.shape[0] > 0
    covered = np.vstack([np.asarray(t.covered).reshape(-1, 2) for t in res.tasks])
    assert np.all(np.min(np.hypot(*(covered[:, None, :] - extra[None, :, :]).transpose(2, 0, 1)), axis=1) < 1e-6)
    for t in res.tasks:
        c = np.asarray(t.covered).reshape(-1, 2)
        assert np.all(np.hypot(c[:, 0] - t.x, c[:, 1] - t.y) <= p.max_view_dist_m + 1e-9)
    gone = generate_exploration_tasks(g, pg, np.array([[1.0, 2.0]]), p, blocked=[(5.9, 2.0, 2.0)], targets=extra)
    assert gone.tasks == [] and gone.frontier_points.shape[0] == 0
