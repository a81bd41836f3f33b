"""The mission core's object component: which objects get reconstruction tasks, and when no more."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

import center.core.objects as objects_module
from center.core.objects import ObjectReconstruction, ObjectState, PendingView, ReconPlan
from center.core.params import MissionParams


class Generated(Exception):
    """Raised by the stand-in generator: the object was handed to task generation."""


def _plan(instance: int, x: float, y: float, coverage: float) -> ReconPlan:
    """A reconstruction plan of one frame, its camera 0.2 m east of the base looking at a point 0.8 m east."""
    viewpoint = (x + 0.2, y, 0.8, 0.0, -0.3)
    return ReconPlan(instance, x, y, 0.0, viewpoint, (x + 0.8, y, 0.5), coverage, (viewpoint,))


def _component(budget: int, tasks: int, monkeypatch, **params) -> ObjectReconstruction:
    def generator(observations, *_args, **_kw):
        raise Generated([(o.instance, None if o.taken is None else o.taken.tolist()) for o in observations])

    monkeypatch.setattr(objects_module, "generate_reconstruction_tasks", generator)
    monkeypatch.setattr(ObjectReconstruction, "refresh", lambda self: None)
    params.setdefault("recon_check_pending", False)  # it scores the object's points, which this stand-in has not
    comp = ObjectReconstruction(MissionParams(mission_id="m", recon_task_budget=budget, **params))
    comp.states[5] = ObjectState(5, "sofa", points=5000, dirty=True, tasks=[f"t{i}" for i in range(tasks)])
    monkeypatch.setattr(comp.map, "points", lambda _i: None)
    monkeypatch.setattr(comp.map, "normals", lambda _i: None)
    return comp


def test_an_object_within_its_task_budget_is_assessed(monkeypatch) -> None:
    comp = _component(budget=3, tasks=2, monkeypatch=monkeypatch)
    with pytest.raises(Generated):
        comp.plan(None, None)


def test_an_object_that_spent_its_task_budget_gets_no_more(monkeypatch) -> None:
    comp = _component(budget=2, tasks=2, monkeypatch=monkeypatch)
    assert comp.plan(None, None) == []
    assert [v["status"] for v in comp.views()] == ["task budget spent"]  # what GET /objects shows


def test_no_budget_means_no_limit(monkeypatch) -> None:
    comp = _component(budget=0, tasks=500, monkeypatch=monkeypatch)
    with pytest.raises(Generated):
        comp.plan(None, None)


def test_a_round_assesses_the_objects_that_grew_most_and_an_end_check_all_of_them(monkeypatch) -> None:
    """A task-flow round assesses ``recon_objects_per_round`` objects, those whose scans grew most; the rounds
    that decide the mission's end (and the synchronous ones) every object whose scan grew: a mission must not
    end on "no task left" with objects it never looked at since they grew."""
    comp = _component(budget=12, tasks=0, monkeypatch=monkeypatch)
    for instance, points in ((6, 900), (7, 8000), (8, 400), (9, 3000)):
        comp.states[instance] = ObjectState(instance, "chair", points=points, dirty=True)
    cap = comp.params.recon_objects_per_round
    with pytest.raises(Generated) as one_round:
        comp.plan(None, None)
    assert [i for i, _ in one_round.value.args[0]] == [7, 5, 9][:cap]
    with pytest.raises(Generated) as end_check:
        comp.plan(None, None, every_object=True)
    assert sorted(i for i, _ in end_check.value.args[0]) == [5, 6, 7, 8, 9]


def test_the_tsdf_memory_bound_comes_from_the_mission(tmp_path) -> None:
    bounded = ObjectReconstruction(MissionParams(mission_id="m", tsdf_page_dir=str(tmp_path)))
    assert bounded.tsdf.params.resident_blocks == 192 * 1024 * 1024 // (8 ** 3 * 8)  # 49 152 blocks of 4 KB
    assert bounded.tsdf.paging["paged_tiles"] == 0
    unbounded = ObjectReconstruction(MissionParams(mission_id="m", tsdf_resident_mb=0.0))
    assert unbounded.tsdf.params.resident_blocks == 0 and unbounded.tsdf.paging == {}
    with pytest.raises(ValueError, match="tsdf_resident_mb"):
        objects_module.tsdf_params(MissionParams(mission_id="m", tsdf_resident_mb=1.0))


def test_an_object_with_pending_tasks_waits_for_them_unless_asked(monkeypatch) -> None:
    """By default an object's next views wait until its pending tasks are done; with ``assess_pending``
    it is assessed with their views as taken, until the per-object cap is outstanding."""
    comp = _component(budget=12, tasks=1, monkeypatch=monkeypatch)
    view = (1.0, 2.0, 0.8, 0.5, -0.2)
    comp.states[5].pending.add("t0")
    comp._views["t0"] = PendingView(5, view, 0.4, np.array([view]))
    assert comp.plan(None, None) == []
    with pytest.raises(Generated) as got:
        comp.plan(None, None, assess_pending=True)
    assert got.value.args[0] == [(5, [list(view)])]
    cap = comp.recon_params.max_tasks_per_object
    for i in range(1, cap):
        comp.states[5].pending.add(f"t{i}")
        comp._views[f"t{i}"] = PendingView(5, view, 0.4, np.array([view]))
    assert comp.plan(None, None, assess_pending=True) == []  # the cap is outstanding


def test_spare_robots_get_more_views_of_an_object_whose_views_are_all_pending(monkeypatch) -> None:
    """Robots with nothing to do (``spare``) may have an object assessed again while all of its capped views
    are pending, for as many more views as there are such robots; not again while nothing changed."""
    calls: list[tuple[list, int]] = []

    def generator(observations, _completer, _planning, params, *_args, **_kw):
        calls.append(([o.taken.tolist() for o in observations], params.max_tasks_per_object))
        return SimpleNamespace(objects=[], tasks=[])

    comp = _component(budget=12, tasks=3, monkeypatch=monkeypatch)
    monkeypatch.setattr(objects_module, "generate_reconstruction_tasks", generator)
    cap = comp.recon_params.max_tasks_per_object
    state = comp.states[5]
    state.dirty = False
    for i in range(cap):
        state.pending.add(f"t{i}")
        view = (1.0, 2.0 + i, 0.8, 0.5, -0.2)
        comp._views[f"t{i}"] = PendingView(5, view, 0.4, np.array([view]))
    assert comp.plan(None, None) == [] and not calls
    assert comp.plan(None, None, spare=2) == []
    assert len(calls) == 1 and len(calls[0][0][0]) == cap and calls[0][1] == cap + 2
    comp.plan(None, None, spare=2)
    assert len(calls) == 1  # the same pending views, the same cap: the assessment is not repeated
    comp.plan(None, None, spare=3)
    assert len(calls) == 2 and calls[1][1] == cap + 3


def test_plans_no_robot_got_are_offered_again(monkeypatch) -> None:
    """A reconstruction plan the assignment left out comes back in the next two rounds (not only once the
    object's scan grows), unless a task was made of it or its object got complete."""
    comp = _component(budget=12, tasks=0, monkeypatch=monkeypatch)
    comp.states[5].dirty = False  # nothing to re-assess: only offers come out
    plan = _plan(5, 1.0, 2.0, 3.0)
    other = _plan(5, 3.0, 2.0, 2.0)
    comp.plans_unassigned([plan, other])
    comp.plans_unassigned([plan])  # left out again: keeps the offers it has, no duplicate
    assert comp.plan(None, None) == [plan, other]
    comp.task_created(_task("t9", other))  # a robot got this one
    assert comp.plan(None, None) == [plan]
    assert comp.plan(None, None) == []  # two offers, then the object's own re-assessment takes over
    comp.plans_unassigned([plan])
    comp.task_finished(_task("t9", other), ok=True)  # done: the object is due, and its assessment
    with pytest.raises(Generated):  # replaces what was on offer
        comp.plan(None, None)
    assert comp._released == []


def test_plans_stay_on_offer_until_the_object_is_reassessed_when_asked(monkeypatch) -> None:
    """``recon_reoffer_rounds = 0`` (the NBO baseline, whose robot scans one object at a time): a plan no
    robot got stays on offer round after round, until a fresh assessment of its object replaces it."""
    monkeypatch.setattr(objects_module, "generate_reconstruction_tasks",
                        lambda *_a, **_k: (_ for _ in ()).throw(Generated()))
    monkeypatch.setattr(ObjectReconstruction, "refresh", lambda self: None)
    comp = ObjectReconstruction(MissionParams(mission_id="m", recon_reoffer_rounds=0))
    comp.states[5] = ObjectState(5, "sofa", points=5000, dirty=False)
    plan = _plan(5, 1.0, 2.0, 3.0)
    comp.plans_unassigned([plan])
    for _ in range(10):
        assert comp.plan(None, None) == [plan]
    comp.states[5].dirty = True
    monkeypatch.setattr(comp.map, "points", lambda _i: None)
    monkeypatch.setattr(comp.map, "normals", lambda _i: None)
    with pytest.raises(Generated):
        comp.plan(None, None)
    assert comp._released == []


def _task(task_id: str, plan: ReconPlan):
    from protocol import Task, TaskKind

    return Task(id=task_id, kind=TaskKind.RECONSTRUCTION, x=plan.x, y=plan.y, theta=plan.theta,
                viewpoint=plan.viewpoint, target=plan.target, target_instance=plan.instance, views=plan.wire_views)


def test_fill_views_come_from_the_least_complete_objects_with_none_pending(monkeypatch) -> None:
    """Fill views skip the completeness test (an object judged complete still gets views), take the objects
    with no view pending by mean score, and are generated again only once the object's scan grew or it got
    a task."""
    calls: list[tuple[list[int], float]] = []

    def generator(observations, _completer, _planning, params, *_args, **_kw):
        calls.append(([o.instance for o in observations], params.tau))
        tasks = [SimpleNamespace(instance=o.instance, base_x=1.0, base_y=float(o.instance), base_theta=0.0,
                                 viewpoint=(1.2, float(o.instance), 0.8, 0.0, -0.3), target=(1.8, 2.0, 0.5),
                                 coverage=2.0, views=((1.2, float(o.instance), 0.8, 0.0, -0.3),))
                 for o in observations]
        return SimpleNamespace(objects=[], tasks=tasks)

    comp = _component(budget=12, tasks=0, monkeypatch=monkeypatch)
    monkeypatch.setattr(objects_module, "generate_reconstruction_tasks", generator)
    comp.states[5].mean_score, comp.states[5].complete, comp.states[5].dirty = 0.15, True, False
    comp.states[6] = ObjectState(6, "table", points=3000, mean_score=0.3, dirty=False)
    comp.states[7] = ObjectState(7, "chair", points=3000, mean_score=0.1, dirty=False)
    comp.states[8] = ObjectState(8, "bed", points=3000, mean_score=0.9, dirty=False, pending={"t1"})
    comp.states[9] = ObjectState(9, "lamp", points=3000, mean_score=None)  # never assessed
    comp.states[10] = ObjectState(10, "sofa", points=3000, mean_score=0.8, dirty=True)  # a view since its assessment
    plans = comp.fill_plans(None, None, objects=2)
    assert [p.instance for p in plans] == [6, 5]  # by mean score; pending, unassessed and dirty ones left out
    assert calls == [([6, 5], calls[0][1])] and calls[0][1] < 1e-6  # every object counts as incomplete
    assert comp.fill_plans(None, None, objects=2) == plans and len(calls) == 1  # kept while nothing changed
    comp.states[6].points = 3600  # grew by 20 % (> recon_reassess_growth)
    comp.fill_plans(None, None, objects=2)
    assert calls[-1][0] == [6]
    comp.task_created(_task("t2", plans[1]))  # object 5 got a view: pending now, out of the fill
    assert [p.instance for p in comp.fill_plans(None, None, objects=2)] == [6, 7]
    assert calls[-1][0] == [7]


def test_fill_views_also_come_from_the_objects_nearest_each_waiting_robot(monkeypatch) -> None:
    """Besides the least complete objects, the ``nearest`` objects to each waiting robot (by their points'
    centroid) offer fill views: the least complete ones may lie across the scene, beyond a fill view's time."""
    seen: list[list[int]] = []

    def generator(observations, *_args, **_kw):
        seen.append([o.instance for o in observations])
        tasks = [SimpleNamespace(instance=o.instance, base_x=0.0, base_y=0.0, base_theta=0.0,
                                 viewpoint=(0.0, 0.0, 0.8, 0.0, -0.3), target=(0.5, 0.0, 0.5), coverage=1.0,
                                 views=())
                 for o in observations]
        return SimpleNamespace(objects=[], tasks=tasks)

    comp = _component(budget=12, tasks=0, monkeypatch=monkeypatch)
    monkeypatch.setattr(objects_module, "generate_reconstruction_tasks", generator)
    centres = {5: (20.0, 20.0), 6: (1.0, 0.0), 7: (9.0, 0.0), 8: (0.0, 2.5), 9: (19.0, 0.0)}
    monkeypatch.setattr(comp.map, "points", lambda i: np.array([[*centres[i], 0.4], [*centres[i], 0.6]]))
    for instance, score in ((5, 0.9), (6, 0.1), (7, 0.2), (8, 0.3), (9, 0.15)):
        comp.states[instance] = ObjectState(instance, "chair", points=3000, mean_score=score, dirty=False)
    assert [p.instance for p in comp.fill_plans(None, None, 1)] == [5]  # no robot given: the least complete
    robots = np.array([[0.0, 0.0], [20.0, 0.0]])
    got = [p.instance for p in comp.fill_plans(None, None, 1, robots, nearest=1)]
    assert got == [5, 9, 6]  # the least complete, then robot 1's nearest (9) and robot 0's (6), by mean score
    assert sorted(p.instance for p in comp.fill_plans(None, None, 1, robots[:1], nearest=2)) == [5, 6, 8]
    assert [p.instance for p in comp.fill_plans(None, None, 1, robots, nearest=0)] == [5]


def test_a_lost_robots_view_is_offered_again_unless_its_object_got_complete(monkeypatch) -> None:
    """``task_released`` (a lost robot's task): its viewpoint comes out of the next round's plan, for the other
    robots; once the others' scans complete its object, it is no longer offered."""
    comp = _component(budget=12, tasks=0, monkeypatch=monkeypatch)
    comp.states[5].dirty = False  # nothing to re-assess: only offers come out
    plan = _plan(5, 1.0, 2.0, 3.0)
    task = _task("t4", plan)
    comp.task_created(task)
    comp.task_released(task)
    offered = comp.plan(None, None)
    assert [(p.instance, p.viewpoint, p.target) for p in offered] == [(5, plan.viewpoint, plan.target)]
    assert "t4" not in comp.states[5].pending
    comp.task_released(_task("t6", plan))  # never created here: nothing known of it, nothing offered
    comp.states[5].complete = True
    comp.task_created(task.model_copy(update={"id": "t5"}))
    comp.task_released(task.model_copy(update={"id": "t5"}))
    assert comp.plan(None, None) == []


def test_a_lost_robots_view_is_offered_again_with_its_frames(monkeypatch) -> None:
    """The hand camera's frames the center checked go with the plan: on the wire, back from a lost robot's
    task, and out again."""
    comp = _component(budget=12, tasks=0, monkeypatch=monkeypatch)
    comp.states[5].dirty = False
    views = ((1.2, 2.0, 0.8, 0.0, -0.3), (1.25, 2.1, 0.8, 0.2, -0.3))
    plan = ReconPlan(5, 1.0, 2.0, 0.0, views[0], (1.8, 2.0, 0.5), 3.0, views)
    task = _task("t4", plan)
    assert task.views == [views[0], views[1]]
    comp.task_created(task)
    comp.task_released(task)
    assert [p.views for p in comp.plan(None, None)] == [views]


def test_get_objects_says_why_an_incomplete_object_gets_no_view(monkeypatch) -> None:
    """An assessment that found the object incomplete but no viewpoint for it: GET /objects names the test
    that rejected most candidates, and lists the counts."""
    from center.generation import ObjectAssessment, ReconstructionResult, ViewSearch

    search = ViewSearch(apexes=4, candidates=400)
    search.rejected.update(arm_height=300, not_over_free_floor=100)

    def generator(observations, *_args, **_kw):
        return ReconstructionResult([], [ObjectAssessment(5, "sofa", 0.4, False, 5000, 0, 0.6, "incomplete", search)])

    comp = _component(budget=12, tasks=0, monkeypatch=monkeypatch)
    monkeypatch.setattr(objects_module, "generate_reconstruction_tasks", generator)
    assert comp.plan(None, None) == []
    (view,) = comp.views()
    assert view["status"] == "incomplete, no reachable viewpoint (75% of 400 candidates: arm height)"
    assert view["viewpoint_candidates"] == 400 and view["viewpoint_rejections"]["arm_height"] == 300
    low = ViewSearch(apexes=1, candidates=10)
    low.rejected.update(low_coverage=8, arm_height=2)
    comp.states[5].view_search = low
    assert comp.views()[0]["status"] == "incomplete, no reachable view would see enough of what is missing"


def test_an_object_only_glimpsed_is_assessed_by_the_end_check(monkeypatch) -> None:
    """Below ``recon_min_points`` an object is left to exploration, except in the round that decides the
    mission's end: from ``recon_min_points_final`` points it is assessed there (a lamp seen from a doorway
    with 130 points once ended a mission at 31 % O-Comp, never assessed)."""
    comp = _component(budget=12, tasks=0, monkeypatch=monkeypatch)
    assert comp.params.recon_min_points_final == comp.params.recon_min_points  # the default: no lower floor
    comp.params = dataclasses.replace(comp.params, recon_min_points_final=30)  # the thorough profile's
    p = comp.params
    comp.states[5].points = (p.recon_min_points_final + p.recon_min_points) // 2
    assert comp.plan(None, None) == []
    assert comp.plan(None, None, every_object=True) == []  # a relaxed or synchronous round: not yet
    with pytest.raises(Generated):
        comp.plan(None, None, every_object=True, final_check=True)
    comp.states[5].points = p.recon_min_points_final - 1
    assert comp.plan(None, None, every_object=True, final_check=True) == []


def _view(task_id: str, camera: tuple[float, float, float, float, float]):
    from protocol import Task, TaskKind

    target = (camera[0] + 0.6 * np.cos(camera[3]), camera[1] + 0.6 * np.sin(camera[3]), 0.4)
    return Task(id=task_id, kind=TaskKind.RECONSTRUCTION, x=camera[0], y=camera[1], theta=camera[3],
                target_instance=5, viewpoint=camera, target=target, views=[camera])


def test_pending_views_the_scans_have_seen_through_are_moot(monkeypatch) -> None:
    """While its views are pending, an object whose scan grew by ``recon_reassess_growth`` since it was last
    looked at is scored against its scan now, and each pending view is weighed: one that would see less of
    the missing surface than the search asks of a new view is moot ("view seen through"), one that still
    sees a missing part stays. Nothing else of the object's state changes (its verdict, dirty, assessed
    points: the assessment after its views is the usual one), fill views are not weighed, and the object is
    not weighed again before it grows by as much once more."""
    from tests.center.generation.test_generation_reconstruction import (
        BOX_HI,
        BOX_LO,
        FixedCompleter,
        box_surface,
    )

    full = box_surface(BOX_LO, BOX_HI, 6000)
    scan = {"points": full[full[:, 0] < 3.0]}  # the box's west half scanned
    comp = _component(budget=12, tasks=0, monkeypatch=monkeypatch, recon_check_pending=True)
    comp._completer = FixedCompleter(full)
    monkeypatch.setattr(comp.map, "points", lambda _i: scan["points"])
    state = comp.states[5]
    state.assessed_points, state.completeness = 4000, 0.5
    east = _view("east", (3.9, 2.0, 0.6, np.pi, -0.2))  # looks west at the unscanned east face
    west = _view("west", (2.1, 2.0, 0.6, 0.0, -0.2))  # looks east at the scanned west face
    for task in (east, west):
        comp.task_created(task)
    state.complete = True  # a fill view: made while its object stood judged complete
    comp.task_created(_view("fill", (2.1, 2.0, 0.6, 0.0, -0.2)))
    state.complete = False
    assert comp.plan(None, None) == []  # no assessment while views are pending (the generator would raise)
    assert comp.moot("east") is None and comp.moot("west") == "view seen through" and comp.moot("fill") is None
    assert comp.assessments == 1 and state.checked_points == 5000
    assert not state.complete and state.completeness == 0.5 and state.dirty and state.assessed_points == 4000
    state.points = 5500  # 10 % more than at the check: not weighed again
    comp.plan(None, None)
    assert comp.assessments == 1
    scan["points"], state.points = full, 6000  # now the east face is scanned too
    comp.plan(None, None)
    assert comp.assessments == 2 and comp.moot("east") == "view seen through"
    comp.task_withdrawn("west")
    assert comp.moot("west") is None and "west" not in state.pending


def test_no_view_is_weighed_while_views_are_pending_when_off(monkeypatch) -> None:
    comp = _component(budget=12, tasks=0, monkeypatch=monkeypatch, recon_check_pending=False)
    comp.states[5].assessed_points = 1000
    comp.task_created(_view("west", (2.1, 2.0, 0.6, 0.0, -0.2)))
    assert comp.plan(None, None) == []  # the stand-in generator raises if it is called
    assert comp.assessments == 0 and comp.moot("west") is None


def test_a_view_is_moot_only_when_a_later_assessment_judged_its_object_complete(monkeypatch) -> None:
    from protocol import Task, TaskKind

    comp = _component(budget=12, tasks=0, monkeypatch=monkeypatch)
    plan = _plan(5, 1.0, 2.0, 1.0)
    view = Task(id="v", kind=TaskKind.RECONSTRUCTION, x=1.0, y=2.0, theta=0.0, target_instance=5,
                viewpoint=plan.viewpoint, target=plan.target, views=plan.wire_views)
    comp.task_created(view)
    assert not comp.completed_since("v") and not comp.completed_since("some-exploration-task")
    comp.states[5].complete = True  # a later assessment
    assert comp.completed_since("v") and comp.moot("v") == "object complete"
    fill = view.model_copy(update={"id": "f"})
    comp.task_created(fill)  # made for an object already judged complete
    assert not comp.completed_since("f")
    comp.task_withdrawn("v")
    assert not comp.completed_since("v")
