"""The event log's file, and a resumed center that does not log a task's end twice."""

from __future__ import annotations

import json
from pathlib import Path

from center.core.events import EventLog, jsonl_sink, logged_task_ends
from center.core.mission import MissionCore
from center.core.params import MissionParams
from center.core.robots import RobotRecord
from protocol import Task, TaskKind


def test_logged_task_ends_reads_what_the_sink_wrote(tmp_path: Path) -> None:
    path = str(tmp_path / "events.jsonl")
    assert logged_task_ends(path) == set()  # no log yet
    write, close = jsonl_sink(path)
    log = EventLog(sink=write)
    log.emit(1.0, "task_done", robot="r0", task="t3")
    log.emit(2.0, "task_failed", robot="r1", task="t4")
    log.emit(3.0, "path_sent", robot="r0", revision=2)
    log.emit(3.5, "task_done", robot="r0")  # names no task: nothing to skip later
    close()
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(["not", "an", "event"]) + "\n" + '{"t": 4.0, "type": "task_do')  # killed mid-line
    assert logged_task_ends(path) == {"t3", "t4"}


def test_a_task_end_the_log_already_holds_is_not_logged_again() -> None:
    """After a restart the store can be a commit behind the log: a robot reports t7 finished again."""
    core = MissionCore(MissionParams(mission_id="m"))
    core.restore({}, {}, 10.0, logged_ends={"t7"})
    robot = RobotRecord("r0", 0.0, 0.0, 0.0)
    for tid in ("t7", "t8", "t7"):
        core._task_finished(robot, Task(id=tid, kind=TaskKind.EXPLORATION, x=1.0, y=0.0, theta=0.0))
    ends = [e["task"] for e in core.events.recent if e["type"] == "task_done"]
    assert ends == ["t8", "t7"]  # t7's first report after the restart was the logged one; a later one is new
