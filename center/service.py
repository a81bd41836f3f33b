"""The center as a service: a ``Transport`` on one side, the ``MissionCore`` on the other.

Transport callbacks only enqueue raw bytes (Zenoh runs them on its dispatch thread); ``pump`` decodes
and applies them, ``tick`` runs the core and publishes the task paths it returns. The same object runs
in the center process (a worker thread looping pump/tick on a scaled wall clock) and in lockstep runs
(called between simulation steps on a virtual clock with an in-memory transport).
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from protocol import ProtocolError, RobotStatus, decode, decode_scan, encode, keys
from protocol.transport import Closeable, Transport

from .core.mission import MissionCore

if TYPE_CHECKING:
    from .persistence import MissionRecorder

log = logging.getLogger(__name__)
Clock = Callable[[], float]


class CenterService:
    def __init__(self, core: MissionCore, transport: Transport, clock: Clock,
                 recorder: MissionRecorder | None = None) -> None:
        self.core = core
        self.recorder = recorder
        """Writes accepted scans, paths, robots and events to the mission store (None: nothing kept)."""
        self.transport = transport
        self.clock = clock
        self.lock = threading.RLock()
        self.inbox: queue.SimpleQueue[tuple[str, str, Any]] = queue.SimpleQueue()
        self.max_inbox_depth = 0
        self._handles: list[Closeable] = []
        self._mission = core.params.mission_id
        self.path_listeners: list[Callable[[Any], None]] = []
        self._summary: bytes | None = None
        self.batch_s = 0.05
        """A long backlog is applied in batches of about this long, the lock let go in between."""

    # ---------------------------------------------------------------- wiring
    def start(self) -> None:
        m = self._mission
        t = self.transport
        self._handles.append(t.subscribe(keys.all_robots(m, "status"), self._enqueue("status")))
        self._handles.append(t.subscribe(keys.all_robots(m, "scan"), self._enqueue("scan")))
        self._handles.append(t.subscribe_liveliness(keys.all_robots(m, "alive"), self._on_alive))
        self._handles.append(t.declare_queryable(keys.center_state(m), self._on_state_query))
        self._handles.append(t.declare_liveliness(keys.center_alive(m)))  # agents buffer scans while it is gone

    def _enqueue(self, leaf: str) -> Callable[[str, bytes], None]:
        def handler(key: str, payload: bytes) -> None:
            self.inbox.put((leaf, key, payload))

        return handler

    def _on_alive(self, key: str, alive: bool) -> None:
        self.inbox.put(("alive", key, alive))

    def _on_state_query(self, key: str) -> bytes:
        # answered from the copy taken after the last batch (never waits for a long one: agents read their
        # acknowledgements here, and a Zenoh callback must not block)
        summary = self._summary
        if summary is None:
            with self.lock:
                summary = self._summary = encode(self.core.summary())
        return summary

    def _refresh_summary(self) -> None:
        self._summary = encode(self.core.summary())

    # ---------------------------------------------------------------- work
    def pump(self, limit: int | None = None) -> int:
        """Decode and apply queued messages; returns how many were handled."""
        handled = 0
        depth = self.inbox.qsize()
        self.max_inbox_depth = max(self.max_inbox_depth, depth)
        more = True
        while more:
            batch = 0
            with self.lock:
                self.core.now = max(self.core.now, self.clock())
                t0 = time.monotonic()
                while limit is None or handled < limit:
                    try:
                        leaf, key, payload = self.inbox.get_nowait()
                    except queue.Empty:
                        more = False
                        break
                    handled += 1
                    batch += 1
                    self._apply(leaf, key, payload)
                    if time.monotonic() - t0 >= self.batch_s:
                        break
                else:
                    more = False
                if batch:
                    if self.recorder is not None:
                        self.recorder.commit()  # before the state queryable can acknowledge any of it
                    self._refresh_summary()
            if more:
                time.sleep(0)  # let the API and the queryable in
        return handled

    def _apply(self, leaf: str, key: str, payload: Any) -> None:
        core = self.core
        try:
            mission, robot_id, key_leaf = keys.parse_robot_key(key)
            if mission != self._mission:
                raise ProtocolError("key", f"mission {mission} is not {self._mission}", key)
            if leaf == "alive":
                core.handle_liveliness(robot_id, bool(payload))
                return
            if leaf == "status":
                msg = decode(payload, RobotStatus, key=key)
            else:
                msg = decode_scan(payload, key=key)
            if msg.robot_id != robot_id:
                raise ProtocolError("key", f"message of {msg.robot_id} published under {robot_id}", key)
            if leaf == "status":
                core.handle_status(msg, len(payload))
                if self.recorder is not None:
                    self.recorder.status(robot_id)
            elif core.handle_scan(msg, len(payload)) and self.recorder is not None:
                self.recorder.scan(msg, payload)
        except ProtocolError as exc:
            core.reject(exc, key)
        except Exception as exc:  # a bug must never take the center down: count it, log it, go on
            log.exception("failed to handle message on %s", key)
            core.reject(ProtocolError("internal", f"{type(exc).__name__}: {exc}", key), key)

    def tick(self) -> int:
        """Run the core at the current time and publish its task paths; returns paths sent."""
        with self.lock:
            updates = self.core.tick(self.clock())
            self._persist(updates)
            self._refresh_summary()
        for path in updates:
            self.publish_path(path)
        return len(updates)

    def _persist(self, paths: list[Any]) -> None:
        """Paths are stored before they are published: a restarted center never sends an older revision."""
        if self.recorder is not None and paths:
            self.recorder.paths(paths)
            self.recorder.commit()

    def publish_path(self, path: Any) -> None:
        self.transport.publish(keys.robot_path(self._mission, path.robot_id), encode(path))
        self.core.events.emit(self.core.now, "path_sent", robot=path.robot_id, revision=path.revision,
                              tasks=len(path.tasks))
        for listener in self.path_listeners:
            listener(path)

    def command(self, action: str) -> str:
        """pause / resume / abort from the API; returns the new state."""
        with self.lock:
            if action == "pause":
                self.core.pause()
            elif action == "resume":
                self.core.resume()
            elif action == "abort":
                paths = self.core.abort()
                self._persist(paths)
                for path in paths:
                    self.publish_path(path)
            else:
                raise ValueError(f"unknown command {action!r}")
            return str(self.core.state)

    def run(self, stop: threading.Event, period_s: float = 0.05, linger_s: float = 1.0) -> None:
        """The center's main loop: until the mission is done (then linger a moment) or ``stop``."""
        done_at: float | None = None
        while not stop.is_set():
            self.pump()
            self.tick()
            if self.core.done:
                done_at = done_at or time.monotonic()
                if time.monotonic() - done_at >= linger_s:
                    break
            stop.wait(period_s)
        self.pump()

    def close(self) -> None:
        for handle in self._handles:
            handle.close()
        self._handles.clear()
