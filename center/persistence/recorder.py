"""What the center writes to its store, and when: the service calls it, the core never does.

Accepted scans and task paths are added as they happen and committed by ``commit`` — the service
commits at the end of every batch of messages, and before it publishes any task path, so what an agent
or the state queryable is told was stored first. Robot records, their trails, events and the mission's
bookkeeping ride along with the same commits.
"""

from __future__ import annotations

import time
from collections import deque
from typing import Any

from protocol import DepthFrame, LidarScan, TaskPath, encode

from ..core.mission import MissionCore
from .records import robot_to_dict
from .store import MissionStore


class MissionRecorder:
    def __init__(self, store: MissionStore, core: MissionCore, bookkeeping_period_s: float = 1.0) -> None:
        self.store = store
        self.core = core
        self.bookkeeping_period_s = bookkeeping_period_s
        self._dirty: set[str] = set()
        self._trail_saved: dict[str, int] = {rid: len(r.trail) for rid, r in core.robots.items()}
        self._targets_saved: set[str] = set()
        self._events: deque[dict[str, Any]] = deque()  # appended from any thread, drained by commit
        self._listen = self._events.append
        self._bookkeeping_at = 0.0
        self.scans_stored = 0
        core.events.listeners.append(self._listen)

    def scan(self, scan: LidarScan | DepthFrame, payload: bytes) -> None:
        kind = "lidar" if isinstance(scan, LidarScan) else f"depth-{scan.sensor}"
        if self.store.add_scan(scan.robot_id, scan.seq, scan.sim_time, kind, bytes(payload)):
            self.scans_stored += 1

    def status(self, robot_id: str) -> None:
        self._dirty.add(robot_id)

    def paths(self, paths: list[TaskPath]) -> None:
        for path in paths:
            self.store.add_path(path.robot_id, path.revision, path.sim_time, encode(path))
            for task in path.tasks:
                if task.id in self._targets_saved:
                    continue
                targets = self.core.task_targets(task.id)
                if targets is not None:
                    self.store.add_task_targets(task.id, path.robot_id, targets)
                    self._targets_saved.add(task.id)
            self._dirty.add(path.robot_id)

    def commit(self, force: bool = False) -> None:
        for rid in sorted(self._dirty):
            robot = self.core.robots.get(rid)
            if robot is None:
                continue
            self.store.put_robot(rid, robot_to_dict(robot))
            saved = self._trail_saved.get(rid, 0)
            if len(robot.trail) > saved:
                self.store.add_trail(rid, robot.trail[saved:])
                self._trail_saved[rid] = len(robot.trail)
        self._dirty.clear()
        events = []
        while self._events:
            events.append(self._events.popleft())
        self.store.add_events(events)
        now = time.monotonic()
        if force or now - self._bookkeeping_at >= self.bookkeeping_period_s:
            self.store.put_meta("bookkeeping", self.core.bookkeeping())
            self._bookkeeping_at = now
        self.store.commit()

    def close(self) -> None:
        if self._listen in self.core.events.listeners:
            self.core.events.listeners.remove(self._listen)
