"""The agent on the wire: encodes what ``AgentCore`` sends, decodes the task paths it receives.

Paths arrive on the transport's thread and are only queued there; ``poll`` (called from the agent's
loop) decodes and applies them. A bad path message is counted and logged, never fatal.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections import Counter

from protocol import Message, ProtocolError, TaskPath, decode, encode, keys
from protocol.transport import Closeable, Transport

from .core import AgentCore
from .drivers.base import Driver
from .params import AgentParams

log = logging.getLogger(__name__)


class AgentNode:
    def __init__(self, mission_id: str, robot_id: str, driver: Driver, transport: Transport,
                 params: AgentParams | None = None) -> None:
        keys.check_id(robot_id, "robot id")
        keys.check_id(mission_id, "mission id")
        self.mission_id = mission_id
        self.robot_id = robot_id
        self.transport = transport
        self.driver = driver
        self.core = AgentCore(mission_id, robot_id, driver, self._send, params)
        self.inbox: queue.SimpleQueue[bytes] = queue.SimpleQueue()
        self.rejected: Counter[str] = Counter()
        self.sent = 0
        self.bytes_sent = 0
        self._handles: list[Closeable] = []
        self._keys = {leaf: f"{keys.ROOT}/{mission_id}/robot/{robot_id}/{leaf}" for leaf in ("status", "scan")}

    def start(self) -> None:
        path_key = keys.robot_path(self.mission_id, self.robot_id)
        self._handles.append(self.transport.subscribe(path_key, lambda _k, payload: self.inbox.put(payload)))
        self._handles.append(self.transport.declare_liveliness(keys.robot_alive(self.mission_id, self.robot_id)))

    def _send(self, leaf: str, message: Message) -> None:
        payload = encode(message)
        self.transport.publish(self._keys[leaf], payload)
        self.sent += 1
        self.bytes_sent += len(payload)

    def poll(self) -> int:
        """Apply received task paths; returns how many were adopted."""
        adopted = 0
        while True:
            try:
                payload = self.inbox.get_nowait()
            except queue.Empty:
                return adopted
            try:
                path = decode(payload, TaskPath, key=keys.robot_path(self.mission_id, self.robot_id))
            except ProtocolError as exc:
                self.rejected[exc.reason] += 1
                log.warning("%s: dropped bad path message: %s", self.robot_id, exc)
                continue
            if self.core.on_path(path):
                adopted += 1

    def step(self, now: float, dt: float) -> None:
        """One tick: let the body move for ``dt``, take new paths, run the task state machine."""
        self.driver.advance(dt)
        self.poll()
        self.core.step(now)

    def run(self, clock: object, stop: threading.Event, period_s: float = 0.05) -> None:
        """Loop on a ``MissionClock`` until ``stop`` is set."""
        now_fn = clock  # a callable returning simulated seconds
        last = now_fn()  # type: ignore[operator]
        while not stop.is_set():
            now = now_fn()  # type: ignore[operator]
            self.step(now, max(0.0, now - last))
            last = now
            stop.wait(period_s)

    def close(self) -> None:
        for handle in reversed(self._handles):
            handle.close()
        self._handles.clear()
