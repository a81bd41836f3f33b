"""The mission core: start, task-flow triggering, appended paths, end detection, robot loss."""

from __future__ import annotations

import numpy as np
import pytest

from center.core.metrics import mission_metrics
from center.core.mission import MissionCore, MissionState
from center.core.params import MissionParams
from protocol import Mode, Pose2D, RobotState, RobotStatus, TaskKind


def _status(robot: str, seq: int, t: float, x: float = 1.0, y: float = 1.0, **kw) -> RobotStatus:
    return RobotStatus(mission_id="m", robot_id=robot, seq=seq, sim_time=t, pose=Pose2D(x=x, y=y, theta=0.0),
                       mode=Mode.EXPLORER, state=kw.pop("state", RobotState.IDLE), **kw)


def test_a_joining_robot_first_turns_around() -> None:
    core = MissionCore(MissionParams(mission_id="m"))
    core.handle_status(_status("r0", 1, 0.0, x=2.0, y=3.0))
    paths = core.tick(0.0)
    assert core.state is MissionState.RUNNING
    assert len(paths) == 1 and paths[0].robot_id == "r0" and paths[0].revision == 0
    (turn,) = paths[0].tasks
    assert turn.kind is TaskKind.TURNAROUND and (turn.x, turn.y) == (2.0, 3.0)


def test_stale_and_duplicate_statuses_are_ignored() -> None:
    core = MissionCore(MissionParams(mission_id="m"))
    core.handle_status(_status("r0", 5, 10.0, x=2.0))
    core.handle_status(_status("r0", 5, 10.0, x=9.0))
    core.handle_status(_status("r0", 4, 9.0, x=9.0))
    assert core.robots["r0"].x == 2.0 and core.counters.stale == 2


def test_status_for_another_mission_is_rejected() -> None:
    core = MissionCore(MissionParams(mission_id="m"))
    other = RobotStatus(mission_id="x", robot_id="r0", seq=1, sim_time=0.0, pose=Pose2D(x=0, y=0, theta=0),
                        mode=Mode.EXPLORER, state=RobotState.IDLE)
    core.handle_status(other)
    assert not core.robots and core.counters.rejected_by_reason["mission"] == 1


def test_silent_robot_is_marked_lost_and_its_tasks_released(mini_mission) -> None:
    mm = mini_mission(robots=2, lost_timeout_s=5.0)
    mm.step(150)  # turn-arounds done, exploration tasks handed out
    r1 = mm.core.robots["r1"]
    assert len(r1.path) > 1
    mm.nodes.pop(1)  # r1 goes silent
    mm.step(50)
    assert r1.lost
    assert r1.remaining == 0  # every unfinished task is released, the one in progress too
    lost = [e for e in mm.core.events.recent if e["type"] == "robot_lost"]
    assert lost and lost[0]["robot"] == "r1"
    mm.run_until_done(900)
    assert mm.core.state is MissionState.FINISHED


def test_a_stalled_center_does_not_blame_the_robots() -> None:
    """A center that stood still (SIGSTOP, a hung host) wakes with every status older than the loss timeout:
    the robots' silence counts from its waking, so only a robot still silent a timeout later is lost."""
    core = MissionCore(MissionParams(mission_id="m", expected_robots=2, lost_timeout_s=10.0))
    for i, rid in enumerate(("r0", "r1")):
        core.handle_status(_status(rid, 1, 0.0, x=1.0 + i))
    core.tick(0.0)
    core.tick(1.0)
    core.tick(40.0)  # 39 s with no tick at all
    assert not any(r.lost for r in core.robots.values())
    assert [e["seconds"] for e in core.events.recent if e["type"] == "center_stalled"] == [39.0]
    assert (core.stalls, core.stalled_s) == (1, 39.0)
    assert mission_metrics(core)["center_stalls"] == {"count": 1, "seconds": 39.0}  # what `asyncscan run` warns of
    for t in range(41, 50):  # r0's heartbeats get through; r1 stays silent
        core.handle_status(_status("r0", t, float(t)))
        core.tick(float(t))
    assert not core.robots["r1"].lost
    core.handle_status(_status("r0", 51, 51.0))
    core.tick(51.0)
    assert core.robots["r1"].lost and not core.robots["r0"].lost


def test_two_robot_mission_explores_and_ends_by_itself(mini_mission) -> None:
    # long paths go out without their finished head; the paper's exploration score, since with the view gain
    # this mission takes too few tasks for a path to be cut
    mm = mini_mission(robots=2, path_window_tasks=6, exploration={"w_gain": 0.0})
    mm.run_until_done(900)
    core = mm.core
    assert core.state is MissionState.FINISHED, core.end_reason
    # every path began with the turn-around and revisions only grew
    for rid in ("r0", "r1"):
        revs = [p.revision for p in mm.paths if p.robot_id == rid]
        assert revs == sorted(revs) and revs[0] == 0
        first = [p for p in mm.paths if p.robot_id == rid][0]
        assert first.tasks[0].kind is TaskKind.TURNAROUND
    # task-flow: new tasks were appended while the other robot was still busy
    rounds = [e for e in core.events.recent if e["type"] == "planning_round"]
    assert len(rounds) >= 3
    done = [e for e in core.events.recent if e["type"] == "task_done"]
    ids = [e["task"] for e in done]
    assert len(ids) == len(set(ids))  # no task done twice
    assert any(p.offset > 0 for p in mm.paths), [len(p.tasks) for p in mm.paths]
    for rid in ("r0", "r1"):  # the agents counted in whole-path indices all along
        robot = core.robots[rid]
        assert robot.task_index == len(robot.path)
    # the map covers both rooms: west (x<4) and east (x>4) interiors are known
    state, win = core.map.state()
    assert core.map.known_at(np.array([[2.0, 4.0], [6.0, 3.5], [7.5, 4.5], [0.5, 0.5]])).all()
    assert core.map.known_free_area_m2() > 25.0


def test_other_robots_are_not_mapped_as_obstacles(mini_mission) -> None:
    mm = mini_mission(robots=2)
    mm.step(40)  # both robots turned around near each other; each sees the other's body in its lidar
    grid = mm.core.map.combined()
    for robot in mm.core.robots.values():
        iy, ix = grid.world_to_cell(np.array([[robot.x, robot.y]]))
        window = grid.state((int(iy[0]) - 4, int(iy[0]) + 5, int(ix[0]) - 4, int(ix[0]) + 5))
        assert not (window == 2).any(), f"robot {robot.id} was mapped as an obstacle"


def test_synchronous_variant_waits_for_all_robots(mini_mission) -> None:
    mm = mini_mission(robots=2, synchronous=True)
    mm.run_until_done(1200)
    assert mm.core.state is MissionState.FINISHED
    for e in (e for e in mm.core.events.recent if e["type"] == "planning_round" and e["assigned"]):
        assert sorted(e["robots"]) == ["r0", "r1"]  # everyone was out of work when it planned


@pytest.mark.parametrize("synchronous", [False, True])
def test_the_assigner_is_told_whether_the_fleet_waits_for_the_round(mini_mission, synchronous: bool) -> None:
    """The MDMTSP's move search is for rounds every robot waits for: the planner says which rounds those are."""
    mm = mini_mission(robots=2, synchronous=synchronous)
    inner, seen = mm.core.assigner, []

    class Recording:
        name = inner.name

        def assign(self, problem):
            seen.append(problem.synchronous)
            return inner.assign(problem)

    mm.core.assigner = Recording()
    mm.step(60)
    assert seen and set(seen) == {synchronous}


def test_pause_resume_abort() -> None:
    core = MissionCore(MissionParams(mission_id="m"))
    core.handle_status(_status("r0", 1, 0.0))
    core.tick(0.0)
    core.pause()
    assert core.state is MissionState.PAUSED and core.tick(1.0) == []
    core.resume()
    assert core.state is MissionState.RUNNING
    core.abort("test")
    assert core.done and core.state is MissionState.ABORTED and core.end_reason == "test"


def test_duplicate_scans_are_integrated_once() -> None:
    from protocol import LidarScan

    core = MissionCore(MissionParams(mission_id="m"))
    core.handle_status(_status("r0", 1, 0.0))
    scan = LidarScan(mission_id="m", robot_id="r0", seq=5, sim_time=0.5, pose=Pose2D(x=1, y=1, theta=0),
                     angles=np.linspace(-3, 3, 16, dtype=np.float32), ranges=np.full(16, 2.0, np.float32),
                     max_range=5.0)
    assert core.handle_scan(scan) and not core.handle_scan(scan)  # a re-send after a cut
    assert core.counters.scans == 1 and core.counters.duplicates == 1
    assert core.summary().robots[0].scan_seq == 5  # the agent's acknowledgement
    assert core.handle_scan(scan.model_copy(update={"seq": 7}))  # 6 is still on its way (or lost)
    ack = core.summary().robots[0]
    assert (ack.scan_seq, ack.scan_seq_max) == (5, 7)  # 6 stays unacknowledged: the agent sends it again


def test_a_path_the_robot_has_not_acknowledged_is_sent_again() -> None:
    core = MissionCore(MissionParams(mission_id="m", path_resend_s=5.0))
    core.handle_status(_status("r0", 1, 0.0))
    assert [p.revision for p in core.tick(0.0)] == [0]
    core.now = 2.0
    core.handle_status(_status("r0", 2, 2.0))  # still on revision -1: the path may be on its way
    assert core.tick(2.0) == []
    core.now = 6.0
    core.handle_status(_status("r0", 3, 6.0))  # five seconds later: it got lost, send it again
    assert [(p.revision, p.finished) for p in core.tick(6.0)] == [(0, 0)]


def test_the_viewpoint_history_survives_a_restart() -> None:
    """Which viewpoints were tried (and what they gained) is not in the scans: the bookkeeping carries it."""
    import json

    core = MissionCore(MissionParams(mission_id="m"))
    core.handle_status(_status("r0", 1, 0.0))
    vp = (1.0, 2.0, 0.8, 0.5, -0.2)
    for _ in range(3):
        core.objects.history.record(7, vp, 0.40, 0.40)  # three useless scans from one spot
    core.objects._awaiting.append((9, vp, 120.0))
    data = json.loads(json.dumps(core.bookkeeping()))  # what the store keeps

    fresh = MissionCore(MissionParams(mission_id="m"))
    fresh.handle_status(_status("r0", 1, 0.0))
    fresh.restore(data, {}, 10.0)
    assert fresh.objects.history.to_dict() == core.objects.history.to_dict()
    assert fresh.objects.history.is_blocked(7, np.array([vp])).tolist() == [True]
    assert fresh.objects._awaiting == [(9, vp, 120.0)]


def test_a_long_path_is_sent_from_near_its_first_unfinished_task() -> None:
    """Paths only grow; past ``path_window_tasks`` the finished head is left out (``TaskPath.offset``)."""
    from protocol import Task

    core = MissionCore(MissionParams(mission_id="m", path_window_tasks=10))
    core.handle_status(_status("r0", 1, 0.0))
    robot = core.robots["r0"]
    robot.path = [Task(id=f"t{i}", kind=TaskKind.EXPLORATION, x=1.0, y=1.0, theta=0.0) for i in range(30)]
    robot.task_index = 25
    msg = core.path_of("r0")
    assert msg.offset == 21 and msg.finished == 25 and [t.id for t in msg.tasks][:5] == ["t21", "t22", "t23",
                                                                                        "t24", "t25"]
    robot.path = robot.path[:8]
    robot.task_index = 5
    assert core.path_of("r0").offset == 0  # a short path goes whole


def test_a_mission_whose_tasks_no_robot_takes_ends_instead_of_waiting_out_the_clock(monkeypatch) -> None:
    """Every robot idle, nothing new scanned, and the end check's tasks went to no one: a later round would
    see the same maps, so the mission ends (an NBO x1 run used to sit idle until its time limit)."""
    core = MissionCore(MissionParams(mission_id="m", expected_robots=1, end_quiet_s=2.0))
    core.handle_status(_status("r0", 1, 0.0))
    core.tick(0.0)  # the turn-around path
    core.now = 1.0
    core.handle_status(_status("r0", 2, 1.0, path_revision=0, task_index=1))  # done, idle
    rounds = []

    def unassignable_round(active, final_check=False):
        rounds.append(core.now)  # what a real round leaves behind: three tasks generated, none assigned
        core._last_plan_time, core._scans_since_plan = core.now, 0
        core._empty_rounds += 1
        for robot in active:
            robot.planned_key = (robot.revision, robot.task_index)
        return [], 3

    monkeypatch.setattr(core, "_plan_round", unassignable_round)
    t = 1.0
    while core.state is MissionState.RUNNING and t < 60.0:
        t += 0.5
        core.handle_status(_status("r0", int(t * 10), t, path_revision=0, task_index=1))
        core.tick(t)
    assert core.state is MissionState.FINISHED and "no task any robot can take" in core.end_reason
    assert t < 10.0 and len(rounds) <= 2  # one round, one end check, then the end


@pytest.mark.parametrize("says", [True, False])
def test_the_end_check_runs_once_every_scan_a_robot_took_is_in(monkeypatch, says: bool) -> None:
    """A status names the robot's latest scan: with all of them in, nothing is in flight and the end check
    runs at once; with one on its way, it waits for it; an agent that does not say gets the quiet period."""
    from protocol import LidarScan

    core = MissionCore(MissionParams(mission_id="m", expected_robots=1, end_quiet_s=3.0))
    core.handle_status(_status("r0", 1, 0.0))
    core.tick(0.0)  # the turn-around path
    checks: list[tuple[float, bool]] = []

    def empty_round(active, final_check=False, relaxed=False):
        checks.append((core.now, final_check))
        core._last_plan_time, core._scans_since_plan = core.now, 0
        for robot in active:
            robot.planned_key = (robot.revision, robot.task_index)
        return [], 0

    monkeypatch.setattr(core, "_plan_round", empty_round)

    def scan(seq: int, t: float) -> LidarScan:
        return LidarScan(mission_id="m", robot_id="r0", seq=seq, sim_time=t, pose=Pose2D(x=1, y=1, theta=0),
                         angles=np.linspace(-3, 3, 16, dtype=np.float32), ranges=np.full(16, 2.0, np.float32),
                         max_range=5.0)

    core.now = 1.0
    assert core.handle_scan(scan(1, 0.5)) and core.handle_scan(scan(2, 0.9))
    core.handle_status(_status("r0", 2, 1.0, path_revision=0, task_index=1, scans_taken=3 if says else 0))
    core.tick(1.0)
    assert core.state is MissionState.RUNNING and not any(final for _, final in checks)  # scan 3 on its way
    core.now = 1.2
    assert core.handle_scan(scan(3, 1.0))
    t = 1.2
    core.tick(t)
    while core.state is MissionState.RUNNING and t < 10.0:
        t = round(t + 0.2, 1)
        core.handle_status(_status("r0", int(t * 10), t, path_revision=0, task_index=1,
                                   scans_taken=3 if says else 0))
        core.tick(t)
    assert core.state is MissionState.FINISHED
    end_check = [when for when, final in checks if final]
    assert end_check == ([1.2] if says else [pytest.approx(4.2)])  # at once / after end_quiet_s of quiet


def test_a_robot_that_failed_a_task_gets_its_next_routes_from_where_it_stopped(mini_mission) -> None:
    mm = mini_mission(robots=2)
    core = mm.core
    for _ in range(400):
        mm.step(5)
        pending = [r for r in core.robots.values() if r.remaining >= 2 and r.path[r.task_index].route]
        if pending:
            break
    assert pending, "no robot with two tasks queued"
    robot = pending[0]
    failed = robot.path[robot.task_index]
    robot.x, robot.y = (robot.x + failed.x) / 2, (robot.y + failed.y) / 2  # stopped half-way there
    robot.failed.add(failed.id)
    robot.task_index += 1
    core._task_finished(robot, failed)
    revision = robot.revision
    updates = core.tick(core.now)
    nxt = robot.path[robot.task_index]
    assert robot.revision == revision + 1 and any(p.robot_id == robot.id for p in updates)
    assert np.allclose(nxt.route[0], (robot.x, robot.y))  # not from the failed task's viewpoint
    assert np.allclose(nxt.route[-1], (nxt.x, nxt.y))
    rerouted = [e for e in core.events.recent if e["type"] == "path_rerouted"]
    assert rerouted and rerouted[-1]["robot"] == robot.id
    assert robot.id not in core._off_route


def test_an_idle_robot_standing_off_its_next_route_gets_routes_from_where_it_stands(mini_mission) -> None:
    """A robot that backed out of a spot it was wedged in waits, tasks left, away from where its next route
    starts: it gets routes from where it stands (not only robots that just failed a task)."""
    from protocol import RobotState

    mm = mini_mission(robots=2)
    core = mm.core
    for _ in range(400):
        mm.step(5)
        pending = [r for r in core.robots.values() if r.remaining >= 1 and r.path[r.task_index].route
                   and r.acked_revision >= r.revision]
        if pending:
            break
    assert pending, "no robot with a task queued"
    robot = pending[0]
    nxt = robot.path[robot.task_index]
    assert core._standing_off_route(list(core.robots.values())) == set()  # on its route, or busy: nothing
    robot.state = RobotState.IDLE
    start = np.asarray(nxt.route[0])
    robot.x, robot.y = float(start[0]) - 0.6, float(start[1])  # backed out 0.6 m
    revision = robot.revision
    core.tick(core.now)
    again = robot.path[robot.task_index]
    assert robot.revision == revision + 1 and again.id == nxt.id
    assert np.allclose(again.route[0], (robot.x, robot.y), atol=0.11)
    robot.acked_revision = robot.revision
    assert robot.id not in core._standing_off_route(list(core.robots.values()))  # once, not every tick


def test_idle_robots_get_given_up_frontiers_again_before_every_robot_runs_dry(mini_mission) -> None:
    # the idle robot must not take the other's queue (by stealing or by the tail re-assignment), nor get a fill
    # view of an object while it waits; the busy robot's extra task below may copy a view of an object the relaxed
    # round then judges complete, which must stay to keep it busy
    mm = mini_mission(robots=2, work_stealing=False, tail_rebalance=False, recon_fill_nearest=0,
                      recon_withdraw_complete=False)
    core = mm.core
    mm.step(100)  # turn-arounds done, the first exploration tasks out (frontier left to give up)
    active = list(core.robots.values())
    discs = np.array([(r.x, r.y, core.params.robot_radius_m) for r in active])
    assert len(core.planner.frontier_cells(core.map.snapshot(discs))) > 0
    # attempts on a 0.7 m lattice over the frontiers, each as often as the limit: every frontier point lies
    # within the blocking radius (0.6 m) of a given-up point, and no point has more attempts than the limit
    gx, gy = np.meshgrid(np.arange(-1.0, 9.5, 0.7), np.arange(-1.0, 6.5, 0.7))  # the two-room scene and more
    lattice = np.column_stack([gx.ravel(), gy.ravel()])
    core._attempts = [lattice] * core.params.max_frontier_attempts
    idle, busy = active
    for task in idle.path[idle.task_index :]:  # one robot ran dry, the other still works
        core._task_targets.pop(task.id, None)
    idle.path = idle.path[: idle.task_index]
    idle.planned_key = None
    for task in busy.path[busy.task_index :]:  # its queue keeps it busy but claims no frontier, whichever robot
        core._task_targets.pop(task.id, None)  # the rounds so far gave which frontier's view
    busy.path = busy.path + [busy.path[-1].model_copy(update={"id": "keep-busy"})]
    core.tick(core.now + 0.2)
    rounds = [e for e in core.events.recent if e["type"] == "planning_round"][-2:]
    assert rounds[0]["generated"] == 0 and not rounds[0]["relaxed"]  # every frontier given up
    assert rounds[1]["relaxed"] and rounds[1]["assigned"] > 0 and not rounds[1]["final_check"]
    assert idle.remaining > 0


def test_trail_cells_are_gathered_incrementally_and_match_the_whole_trail() -> None:
    from center.planning import densify_trail

    core = MissionCore(MissionParams(mission_id="m"))
    for rid, y in (("r0", 1.0), ("r1", 3.0)):
        core.handle_status(_status(rid, 1, 0.0, x=1.0, y=y))
    r0, r1 = core.robots["r0"], core.robots["r1"]
    r0.trail += [(float(t), 1.0 + 0.6 * t, 1.0) for t in range(1, 5)]
    first = core._trail_points()
    r0.trail += [(float(t), 1.0 + 0.6 * t, 1.0) for t in range(5, 9)]  # reported after that round
    r1.trail += [(1.0, 1.0, 3.5)]
    cells = core._trail_points()
    res, ox, oy = core.params.planning_resolution_m, core.map.lidar.origin_x, core.map.lidar.origin_y
    whole = np.vstack([densify_trail(np.asarray(r.trail)[:, 1:], res / 2) for r in (r0, r1)])
    expected = {(int(np.floor((x - ox) / res)), int(np.floor((y - oy) / res))) for x, y in whole}
    got = {(int(np.floor((x - ox) / res)), int(np.floor((y - oy) / res))) for x, y in cells}
    assert got == expected and len(cells) == len(got) and len(first) < len(cells)
    assert not any(abs(y - 2.0) < 0.5 for _, y in cells)  # r0's and r1's trails are never joined


def test_a_robot_whose_path_ends_on_an_object_has_it_in_focus() -> None:
    """The NBO baseline keeps a robot on the object its path ends at (its object of interest)."""
    from center.core.robots import RobotRecord
    from protocol import Task, TaskKind

    robot = RobotRecord("r0", 0.0, 0.0, 0.0)
    assert robot.focus_instance() is None
    robot.path.append(Task(id="t1", kind=TaskKind.RECONSTRUCTION, x=1.0, y=0.0, theta=0.0,
                           viewpoint=(1.0, 0.0, 0.8, 0.0, 0.0), target=(1.5, 0.0, 0.5), target_instance=7,
                           views=[(1.0, 0.0, 0.8, 0.0, 0.0)]))
    assert robot.focus_instance() == 7
    robot.path.append(Task(id="t2", kind=TaskKind.EXPLORATION, x=2.0, y=0.0, theta=0.0))
    assert robot.focus_instance() is None


@pytest.mark.parametrize("slack", [True, False])
def test_exploration_tasks_carry_the_heading_their_camera_can_spare(mini_mission, slack: bool) -> None:
    mm = mini_mission(robots=2, view_heading_slack=slack)
    mm.step(40)
    core = mm.core
    tasks = {t.id: t for p in mm.paths for t in p.tasks if t.kind is TaskKind.EXPLORATION}
    assert tasks
    if not slack:
        assert all(t.theta_tolerance is None for t in tasks.values())
        return
    assert any(t.theta_tolerance for t in tasks.values())
    half = np.deg2rad(0.5 * core.planner.exploration.fov_deg - core.params.view_heading_margin_deg)
    for t in tasks.values():
        v = core._task_targets[t.id] - np.array([t.x, t.y])
        for turn in (-(t.theta_tolerance or 0.0), t.theta_tolerance or 0.0):  # in view at either edge
            rel = (np.arctan2(v[:, 1], v[:, 0]) - (t.theta + turn) + np.pi) % (2 * np.pi) - np.pi
            assert np.all(np.abs(rel) <= half + 1e-9)


@pytest.mark.parametrize("synchronous", [False, True])
def test_the_rounds_that_decide_the_end_assess_every_object_that_grew(mini_mission, synchronous: bool) -> None:
    """A task-flow round assesses a few objects (``recon_objects_per_round``); the end check and the relaxed
    rounds assess every object whose scan grew since it was last looked at, and so does every synchronous
    round (NoFlow's ten rounds a mission assessed 30 growths and it ended with a third of its objects
    incomplete, never looked at again)."""
    mm = mini_mission(robots=2, synchronous=synchronous)
    core = mm.core
    rounds: list[tuple[bool, bool]] = []
    calls: list[bool] = []
    plan_round, plan = core._plan_round, core.objects.plan

    def recording_round(active, final_check=False, relaxed=False):
        rounds.append((final_check, relaxed))
        return plan_round(active, final_check=final_check, relaxed=relaxed)

    finals: list[bool] = []

    def recording_plan(*args, **kwargs):
        calls.append(bool(kwargs.get("every_object", False)))
        finals.append(bool(kwargs.get("final_check", False)))
        return plan(*args, **kwargs)

    core._plan_round = recording_round
    core.objects.plan = recording_plan
    mm.run_until_done(900)
    assert core.state is MissionState.FINISHED and len(calls) == len(rounds) > 2
    deciding = [final or relaxed or synchronous for final, relaxed in rounds]
    assert calls == deciding and any(deciding)
    assert synchronous or not all(deciding)
    assert finals == [final for final, _ in rounds] and any(finals)  # only the end check lowers the point floor
