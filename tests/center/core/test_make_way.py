"""Where a robot in another robot's way steps aside to (center/core/make_way.py)."""

from __future__ import annotations

import numpy as np

from center.core.make_way import make_way_spot
from center.mapping import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from center.planning import PlanningGrid
from tests.center.grids import cell_centres


def _corridor_grid() -> OccupancyGrid:
    """A 10 x 1 m corridor (y in [0, 1]) with a 1.2 x 1.2 m alcove on its north side at x in [6, 7.2]."""
    g = OccupancyGrid(resolution=0.05, extent_m=16.0, center_xy=(5.0, 1.0))
    c = cell_centres(g)
    x, y = c[..., 0], c[..., 1]
    st = np.full(g.shape, UNKNOWN, dtype=np.int8)
    st[(x > -0.1) & (x < 10.1) & (y > -0.1) & (y < 2.3)] = OCCUPIED
    st[(x >= 0) & (x < 10) & (y >= 0) & (y < 1.0)] = FREE
    st[(x >= 6.0) & (x < 7.2) & (y >= 1.0) & (y < 2.2)] = FREE
    g.set_states(st)
    return g


def _corridor_with_alcove() -> PlanningGrid:
    return PlanningGrid.from_occupancy(_corridor_grid(), robot_radius=0.3)


def test_a_robot_in_a_corridor_steps_into_the_alcove_off_the_others_way() -> None:
    pg = _corridor_with_alcove()
    way = np.array([[1.0, 0.5], [9.0, 0.5]])  # the other robot drives the corridor's length
    spot = make_way_spot(pg, np.array([5.0, 0.5]), way, clearance=0.8)
    assert spot is not None
    assert 6.0 <= spot[0] <= 7.2 and spot[1] >= 1.3  # in the alcove, 0.8 m off the corridor's axis
    assert pg.route(np.array([5.0, 0.5]), spot) is not None
    # from a dead end far from the alcove there is no spot within reach: it stays (None)
    assert make_way_spot(pg, np.array([0.5, 0.5]), way, clearance=0.8, max_travel_m=3.0) is None


def _two_robots_in_the_corridor():
    from center.core.mission import MissionCore
    from center.core.params import MissionParams
    from center.core.world_map import MapSnapshot
    from protocol import Mode, Pose2D, RobotState, RobotStatus

    core = MissionCore(MissionParams(mission_id="m", robot_ids=("r0", "r1")))
    snapshot = MapSnapshot(_corridor_grid(), 0.3, 0.1)
    core._planning_snapshot = lambda active, bumps=True, around=None: snapshot  # the corridor as the map
    for rid, x in (("r0", 3.0), ("r1", 6.6)):
        core.handle_status(RobotStatus(mission_id="m", robot_id=rid, seq=1, sim_time=0.0,
                                       pose=Pose2D(x=x, y=0.5, theta=0.0), mode=Mode.EXPLORER,
                                       state=RobotState.IDLE))
    r0, r1 = core.robots["r0"], core.robots["r1"]
    for r in (r0, r1):
        r.path, r.task_index = [], 0  # no start-up turn-around: nothing to do yet
        r.acked_revision = r.revision
    return core, snapshot, r0, r1


def _task(tid: str, x: float, start: float):
    from protocol import Task, TaskKind

    return Task(id=tid, kind=TaskKind.EXPLORATION, x=x, y=0.5, theta=0.0, route=[(start, 0.5), (x, 0.5)])


def test_the_robot_that_gives_way_steps_into_the_alcove() -> None:
    from protocol import RobotState, TaskKind

    core, snapshot, r0, r1 = _two_robots_in_the_corridor()
    r0.path, r0.state = [_task("t1", 9.0, 3.0)], RobotState.MOVING  # r0 drives east through r1's spot
    # r1 idles in r0's way: r1 is sent aside (a turn-around in the alcove, then nothing)
    aside, moved = core._give_way(r0, [r1], [r0, r1], snapshot, snapshot)
    assert aside is None and [m.robot_id for m in moved] == ["r1"]
    spot = r1.path[-1]
    assert spot.kind is TaskKind.TURNAROUND and 6.0 <= spot.x <= 7.2 and spot.y >= 1.3
    assert any(e["type"] == "gave_way" and e["robot"] == "r1" for e in core.events.recent)

    # head on: r1 (later in the roster) drives west; whichever of the two stopped, r1 gives way
    r1.path, r1.task_index, r1.state = [_task("t2", 0.5, 6.6)], 0, RobotState.MOVING
    aside, moved = core._give_way(r0, [r1], [r0, r1], snapshot, snapshot)
    assert aside is None and moved and r1.path[0].kind is TaskKind.TURNAROUND and r1.path[1].id == "t2"
    r1.path, r1.task_index = [_task("t2", 0.5, 6.6)], 0
    aside, moved = core._give_way(r1, [r0], [r0, r1], snapshot, snapshot)
    assert aside is not None and aside.kind is TaskKind.TURNAROUND and aside.y >= 1.3 and not moved

    # r1 scanning at its viewpoint is not interrupted: r0 goes around it (or tries again)
    r1.state = RobotState.SCANNING
    assert core._give_way(r0, [r1], [r0, r1], snapshot, snapshot) == (None, [])
