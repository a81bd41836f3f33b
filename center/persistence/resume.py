"""Rebuild a mission core from its store: robots and paths back, every stored scan replayed in order.

The maps are not stored; they are rebuilt by feeding the stored scans through ``MissionCore.handle_scan``
exactly as the center accepted them. While a scan is replayed the other robots stand where their trails
put them at that scan's time, so their bodies are masked out as they were live. Replaying also rebuilds
the per-robot duplicate filter, so a scan an agent re-sends after the restart is recognised.
"""

from __future__ import annotations

import bisect
import logging
import time
from dataclasses import dataclass

from protocol import ProtocolError, Task, TaskPath, decode, decode_scan

from ..core.mission import MissionCore
from .records import robot_from_dict
from .store import MissionStore

log = logging.getLogger(__name__)
RESUMABLE_STOP = "center stopped"
"""The end reason of a center stopped by a signal: the mission is interrupted, not over."""


class ResumeError(RuntimeError):
    """The stored mission cannot be resumed (missing, already over)."""


@dataclass(frozen=True)
class ResumeReport:
    robots: int
    scans: int
    """Scans replayed into the maps: every scan the store holds."""
    skipped: int
    """Stored scans that no longer decode (e.g. a protocol upgrade in between); should be 0."""
    replay_s: float


def resumable_state(store: MissionStore) -> dict:
    """The stored bookkeeping, with an interrupted mission marked running again; raises when it ended."""
    data = dict(store.get_meta("bookkeeping") or {})
    state = data.get("state", "running")
    if state == "aborted" and data.get("end_reason") == RESUMABLE_STOP:
        data["state"], data["end_reason"] = "running", None
    elif state in ("finished", "aborted", "failed"):
        raise ResumeError(f"mission already {state} ({data.get('end_reason')}); nothing to resume")
    return data


def whole_path(store: MissionStore, latest: TaskPath) -> list[Task]:
    """The robot's whole path: a long one was stored as sent, without its finished head
    (``TaskPath.offset``); the head comes back from older revisions, the newest one covering each index
    (a finished task never changes, an unfinished one may have been withdrawn and replaced since)."""
    tasks: list[Task | None] = [None] * latest.offset + list(latest.tasks)
    missing = latest.offset
    if missing:
        for payload in store.path_payloads_newest_first(latest.robot_id, latest.revision):
            older = decode(payload, TaskPath)
            for i in range(older.offset, min(latest.offset, older.offset + len(older.tasks))):
                if tasks[i] is None:
                    tasks[i] = older.tasks[i - older.offset]
                    missing -= 1
            if missing == 0:
                break
    if missing:
        raise ResumeError(f"the stored paths of {latest.robot_id} do not hold its first {latest.offset} tasks")
    return [t for t in tasks if t is not None]


def resume_mission(core: MissionCore, store: MissionStore, now: float,
                   logged_ends: set[str] | None = None) -> ResumeReport:
    """Bring ``core`` (fresh, built from the stored parameters) to where the stored mission was;
    ``logged_ends``: the tasks whose end the mission's event log holds (``MissionCore.restore``)."""
    data = resumable_state(store)
    t0 = time.perf_counter()
    paths = store.latest_paths()
    trails = store.trails()
    for rid, record in store.robots().items():
        robot = robot_from_dict(record)
        payload = paths.get(rid)
        if payload is not None:
            path = decode(payload, TaskPath)
            robot.path, robot.revision = whole_path(store, path), path.revision
        robot.task_index = min(robot.task_index, len(robot.path))
        robot.trail = list(trails.get(rid, []))
        core.robots[rid] = robot
    final = {rid: (r.x, r.y, r.theta, r.last_seen, r.lost) for rid, r in core.robots.items()}
    times = {rid: [p[0] for p in r.trail] for rid, r in core.robots.items()}
    scans = skipped = 0
    for stored in store.iter_scans():
        for rid, robot in core.robots.items():
            i = bisect.bisect_right(times[rid], stored.sim_time) - 1
            robot.lost = i < 0  # not there yet: not masked out of the others' scans
            if i >= 0:
                robot.last_seen, robot.x, robot.y = robot.trail[i]
        try:
            scan = decode_scan(stored.payload)
        except ProtocolError as exc:
            skipped += 1
            log.warning("stored scan %s/%d no longer decodes: %s", stored.robot, stored.seq, exc)
            continue
        if core.handle_scan(scan, len(stored.payload)):
            scans += 1
        else:
            skipped += 1
    for rid, (x, y, theta, seen, lost) in final.items():
        robot = core.robots[rid]
        robot.x, robot.y, robot.theta, robot.last_seen, robot.lost = x, y, theta, seen, lost
    core.restore(data, store.task_targets(), now, logged_ends)
    core.counters.scans = max(core.counters.scans, scans)  # the bookkeeping may be a commit behind the index
    report = ResumeReport(len(core.robots), scans, skipped, time.perf_counter() - t0)
    log.warning("resumed mission %s: %d robots, %d scans replayed in %.1f s (%d skipped)",
                core.params.mission_id, report.robots, report.scans, report.replay_s, report.skipped)
    return report
