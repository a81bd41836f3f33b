"""Faults in the middle of a lockstep mission: it still finishes, every task done once, no scan lost.

The two-room scene with three robots ends in about a simulated minute; faults are put at fixed steps,
so the runs are as deterministic as the unharmed one.
"""

from __future__ import annotations

import pytest

from center.core.mission import MissionState
from protocol import TaskKind, TaskPath, decode
from sim_agents import faults
from sim_agents.lockstep import LockstepConfig, LockstepWorld, build_lockstep
from sim_agents.scenes import Scene, two_room_scene


@pytest.fixture(scope="module")
def two_rooms() -> Scene:
    """The tiny reference scene: two rooms, one doorway at x=4, y in [2, 3]."""
    return two_room_scene(samples_per_object=200)


def _events(world: LockstepWorld) -> list[dict]:
    seen: list[dict] = []
    world.core.events.listeners.append(seen.append)
    return seen


def _assert_every_task_done_once(world: LockstepWorld, events: list[dict]) -> None:
    finished = [e["task"] for e in events if e["type"] in ("task_done", "task_failed")]
    assert len(finished) == len(set(finished)), "a task was done twice"
    on_paths = [t.id for r in world.core.robots.values() for t in r.path]
    assert len(on_paths) == len(set(on_paths)), "a task is on two robots' paths"
    for robot in world.core.robots.values():
        assert robot.remaining == 0, f"{robot.id} has unfinished tasks"


def _assert_no_scan_lost(world: LockstepWorld) -> None:
    for node in world.nodes:
        record = world.core.robots[node.robot_id].scans
        assert record.missing == 0 and record.highest == node.core.last_scan_seq, (node.robot_id, record)
        assert node.buffer.dropped == 0 and len(node.buffer) == 0


def test_killed_and_cut_off_agents(two_rooms: Scene) -> None:
    world = build_lockstep(two_rooms, LockstepConfig(robots=3), "m", agent_transport=faults.cuttable_agents({"r1"}))
    events = _events(world)
    core = world.core
    # r1 cut off early in the mission and healed 5 s after the center gave it up: it comes back long before the
    # end (when it came after the kill below, the planner's timing decided whether the mission outlasted it)
    cut = faults.node_of(world, "r1")
    world.run_until_done(10.0)
    cut.transport.cut()
    while not core.robots["r1"].lost and world.t < 30.0:
        world.step()
    assert core.robots["r1"].lost and len(cut.buffer) > 0 and not cut.online
    lost_revision = core.robots["r1"].revision
    world.run_until_done(world.t + 5.0)  # it scans on offline: scans the center never saw, flushed when healed
    cut.transport.heal()

    victim = None
    while victim is None and not core.done and world.t < 90:  # kill whoever first holds a reconstruction task
        world.step()
        for robot in core.robots.values():
            pending = [t for t in robot.path[robot.task_index :] if t.kind is TaskKind.RECONSTRUCTION]
            if pending and robot.id != "r1" and not robot.lost:
                victim, viewpoint, instance = robot.id, pending[0].viewpoint, pending[0].target_instance
                faults.kill_agent(world, robot.id)
                break
    assert victim is not None
    while not core.robots[victim].lost:
        world.step()
    lost = next(e for e in events if e["type"] == "robot_lost" and e["robot"] == victim)
    assert lost["tasks_released"] > 0 and lost["reason"] == "liveliness token gone"
    world.step()
    assert any(e["type"] == "planning_round" and e["t"] >= lost["t"] for e in events), "no round at once"
    others = [t for r in core.robots.values() if r.id != victim for t in r.path]
    # the released view goes to another robot, unless the others' scans completed its object meanwhile (then
    # no view of it is needed: which robot gets the first reconstruction view, and when, follows the planner)
    complete = core.objects.states[instance].complete
    assert complete or any(t.kind is TaskKind.RECONSTRUCTION and t.viewpoint == viewpoint for t in others), \
        "not re-offered"

    world.run_until_done(900.0)
    assert core.state is MissionState.FINISHED, core.end_reason
    back = [e for e in events if e["type"] == "robot_back"]
    assert [e["robot"] for e in back] == ["r1"]
    assert cut.core.revision > lost_revision and cut.link.reconnects == 1 and cut.link.flushed > 0
    released = set(next(e for e in events if e["type"] == "robot_lost" and e["robot"] == "r1")["released"])
    assert not released & {t.id for r in core.robots.values() for t in r.path}, "released tasks stayed on a path"
    _assert_every_task_done_once(world, events)
    _assert_no_scan_lost(world)
    world.close()


def test_center_restart_keeps_every_scan(two_rooms: Scene, tmp_path) -> None:
    # paths beyond 3 tasks go out (and are stored) without their finished head: resume must rebuild them
    # the paper's exploration score: with the view gain this two-room mission ends in under a minute, on too
    # few tasks for a window-cut path before the restart at 60 s
    world = build_lockstep(two_rooms, LockstepConfig(robots=2, mission={"path_window_tasks": 3},
                                                     exploration={"w_gain": 0.0}), "m")
    events = _events(world)
    faults.record_center(world, tmp_path)
    world.run_until_done(60.0)
    paths = {rid: [t.id for t in r.path] for rid, r in world.core.robots.items()}
    latest = [decode(p, TaskPath) for p in world.service.recorder.store.latest_paths().values()]
    assert any(p.offset > 0 for p in latest), [(p.offset, len(p.tasks)) for p in latest]
    stored = faults.stop_center(world)
    assert stored == world.core.counters.scans > 0
    faults.step_agents_only(world, 50)  # ten simulated seconds without a center
    assert all(not n.online and len(n.buffer) > 0 for n in world.nodes)
    report = faults.resume_center(world, tmp_path)
    assert report.scans == stored and report.skipped == 0
    assert {rid: [t.id for t in r.path] for rid, r in world.core.robots.items()} == paths
    assert any(e["type"] == "mission_restored" for e in events)  # the resumed core writes to the same log
    world.run_until_done(900.0)
    assert world.core.state is MissionState.FINISHED, world.core.end_reason
    store = world.service.recorder.store
    assert store.scan_count() == world.core.counters.scans == sum(n.core.last_scan_seq for n in world.nodes)
    for node in world.nodes:
        revisions = store.path_revisions(node.robot_id)
        assert revisions == sorted(set(revisions)) and node.core.revision == revisions[-1]
        assert node.link.reconnects == 1
    _assert_every_task_done_once(world, events)
    _assert_no_scan_lost(world)
    world.close()
