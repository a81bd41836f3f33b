"""The agent on the wire: encodes what ``AgentCore`` sends, decodes the task paths it receives.

Paths arrive on the transport's thread and are only queued there; ``poll`` (called from the agent's
loop) decodes and applies them. A bad path message is counted and logged, never fatal.

The link to the center. The agent keeps working on its path whatever happens to the center or the
network, and no scan is lost silently:

- it watches the center's liveliness token and asks the center's state queryable every
  ``ack_period_s`` which of its scans are stored (``RobotSummary.scan_seq``, the acknowledgement);
- online, scans go out at once and are kept (``inflight_max``) until acknowledged; one sent more than
  ``resend_after_s`` ago and still unacknowledged is sent again (the center drops duplicates);
- when the token goes away or the center stops answering for ``center_silence_s``, the unacknowledged
  scans and every new one go into a bounded on-disk ``ScanBuffer`` (oldest dropped, counted);
- when the center answers again, what it acknowledges is forgotten and the rest is flushed in order at
  ``flush_rate_hz`` (the transport publishes with congestion control BLOCK), before live scans resume.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections import Counter, deque
from dataclasses import dataclass
from typing import Any

from protocol import Message, MissionSummary, ProtocolError, TaskPath, decode, encode, keys
from protocol.transport import Closeable, Transport

from .buffer import ScanBuffer
from .core import AgentCore
from .drivers.base import Driver
from .params import AgentParams

log = logging.getLogger(__name__)


@dataclass
class LinkStats:
    """How the link to the center has fared (logged at the end, read by tests and benchmarks)."""

    outages: int = 0
    reconnects: int = 0
    buffered: int = 0
    """Scans that went through the buffer (sent while offline, or unacknowledged when it went away)."""
    flushed: int = 0
    resent: int = 0
    acks: int = 0
    ack_failures: int = 0
    evicted_unacked: int = 0
    """Sent scans pushed out of the re-send window before any acknowledgement (never re-sendable)."""


class AgentNode:
    def __init__(self, mission_id: str, robot_id: str, driver: Driver, transport: Transport,
                 params: AgentParams | None = None, buffer: ScanBuffer | None = None,
                 background_queries: bool = False) -> None:
        keys.check_id(robot_id, "robot id")
        keys.check_id(mission_id, "mission id")
        self.mission_id = mission_id
        self.robot_id = robot_id
        self.transport = transport
        self.driver = driver
        self.params = params or AgentParams()
        self.core = AgentCore(mission_id, robot_id, driver, self._send, self.params)
        self.inbox: queue.SimpleQueue[bytes] = queue.SimpleQueue()
        self.control: queue.SimpleQueue[tuple[str, Any, float]] = queue.SimpleQueue()
        self.rejected: Counter[str] = Counter()
        self.sent = 0
        self.bytes_sent = 0
        self._handles: list[Closeable] = []
        self._keys = {leaf: f"{keys.ROOT}/{mission_id}/robot/{robot_id}/{leaf}" for leaf in ("status", "scan")}
        self._owns_buffer = buffer is None
        self.buffer = buffer if buffer is not None else ScanBuffer(
            None, max_bytes=int(self.params.buffer_max_mb * 1024 * 1024), max_items=self.params.buffer_max_scans)
        self.core.resume_numbering(self.buffer.last_seq)
        self.link = LinkStats()
        self.online = False
        """The center is there and answers: scans go out live."""
        self._token = False
        self._first_ack = True
        self._last_acked = -1
        self._acked_at = 0.0
        self._next_ack = 0.0
        self._now = 0.0
        self._flush_credit = 0.0
        self._inflight: deque[tuple[int, float, bytes]] = deque()
        self._background = background_queries
        self._query_busy = False

    def start(self) -> None:
        m, r = self.mission_id, self.robot_id
        self._handles.append(self.transport.subscribe(keys.robot_path(m, r), lambda _k, payload: self.inbox.put(payload)))
        self._handles.append(self.transport.subscribe_liveliness(
            keys.center_alive(m), lambda _k, alive: self.control.put(("center", alive, 0.0))))
        self._handles.append(self.transport.declare_liveliness(keys.robot_alive(m, r)))

    # ------------------------------------------------------------------ sending
    def _send(self, leaf: str, message: Message) -> None:
        payload = encode(message)
        if leaf == "scan":
            if self.online and not len(self.buffer):
                self._publish_scan(message.seq, payload)  # type: ignore[attr-defined]
            else:
                self.buffer.push(message.seq, payload)  # type: ignore[attr-defined]
                self.link.buffered += 1
        else:
            self.transport.publish(self._keys[leaf], payload)
        self.sent += 1
        self.bytes_sent += len(payload)

    def _publish_scan(self, seq: int, payload: bytes) -> None:
        self.transport.publish(self._keys["scan"], payload)
        self._inflight.append((seq, self._now, payload))
        while len(self._inflight) > self.params.inflight_max:
            self._inflight.popleft()
            self.link.evicted_unacked += 1

    # ------------------------------------------------------------------ receiving
    def poll(self) -> int:
        """Apply received task paths and link events; returns how many paths were adopted."""
        while True:
            try:
                kind, value, at = self.control.get_nowait()
            except queue.Empty:
                break
            if kind == "center":
                self._token = bool(value)
                if self._token:
                    self._next_ack = self._now  # ask at once whether it is really back
            elif kind == "ack":
                self._query_busy = False
                self._on_ack(value, at)
        adopted = 0
        while not self._first_ack:  # no task before the numbering of scans is settled with the center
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
        return adopted

    # ------------------------------------------------------------------ the link to the center
    def _query(self) -> MissionSummary | None:
        try:
            replies = self.transport.query(keys.center_state(self.mission_id), timeout_s=self.params.query_timeout_s)
        except Exception as exc:  # a transport error is an unanswered query, never a crash
            log.debug("%s: state query failed: %s", self.robot_id, exc)
            return None
        for reply in replies:
            try:
                return decode(reply, MissionSummary, key=keys.center_state(self.mission_id))
            except ProtocolError as exc:
                self.rejected[exc.reason] += 1
        return None

    def _query_job(self, at: float) -> None:
        self.control.put(("ack", self._query(), at))

    def _request_ack(self, now: float) -> None:
        self._next_ack = now + self.params.ack_period_s
        if not self._background:
            self._on_ack(self._query(), now)
            return
        if self._query_busy:
            return
        self._query_busy = True
        threading.Thread(target=self._query_job, args=(now,), name=f"ack-{self.robot_id}", daemon=True).start()

    def _on_ack(self, summary: MissionSummary | None, at: float) -> None:
        if summary is None or summary.mission_id != self.mission_id:
            self.link.ack_failures += 1
            return
        self.link.acks += 1
        self._acked_at = max(self._acked_at, at)
        mine = next((r for r in summary.robots if r.id == self.robot_id), None)
        acked = mine.scan_seq if mine is not None else -1
        if self._first_ack and mine is not None and not self._inflight and not len(self.buffer):
            # a restarted agent numbers on after everything the center has (a number in a gap would be
            # taken for a duplicate)
            self.core.resume_numbering(max(acked, mine.scan_seq_max))
        self._first_ack = False
        while self._inflight and self._inflight[0][0] <= acked:
            self._inflight.popleft()
        self.buffer.remove_upto(acked)
        if not self.online and self._token:
            self.online = True
            if self.link.outages:
                self.link.reconnects += 1
                log.warning("%s: center back; %d buffered scans to flush (dropped so far: %d)", self.robot_id,
                            len(self.buffer), self.buffer.dropped)
        # sent long ago and the center took nothing since: lost on the way (a center that only lags behind
        # keeps acknowledging more, and is not flooded with re-sends)
        stuck = acked <= self._last_acked
        self._last_acked = acked
        if stuck and self._inflight and self._inflight[0][1] < at - self.params.resend_after_s:
            self.link.resent += self._spill()

    def _spill(self) -> int:
        """Move the unacknowledged scans back into the buffer (they go out again, in order)."""
        n = len(self._inflight)
        for seq, _, payload in self._inflight:
            self.buffer.push(seq, payload)
        self._inflight.clear()
        self.link.buffered += n
        return n

    def _go_offline(self, why: str) -> None:
        self.online = False
        self.link.outages += 1
        spilled = self._spill()
        log.warning("%s: center unreachable (%s); buffering scans (%d unacknowledged kept)", self.robot_id, why,
                    spilled)

    def _flush(self, dt: float) -> None:
        rate = self.params.flush_rate_hz
        self._flush_credit = min(self._flush_credit + rate * dt, max(rate, 1.0))
        n = int(self._flush_credit)
        if n <= 0:
            return
        batch = self.buffer.peek(n)
        for seq, payload in batch:
            self._publish_scan(seq, payload)
        if batch:
            self.buffer.remove_upto(batch[-1][0])
            self._flush_credit -= len(batch)
            self.link.flushed += len(batch)
            if not len(self.buffer):
                log.warning("%s: buffer flushed (%d scans in all, %d dropped)", self.robot_id, self.link.flushed,
                            self.buffer.dropped)

    def _tend_link(self, now: float, dt: float) -> None:
        self._now = now
        if self.online and not self._token:
            self._go_offline("its liveliness token is gone")
        elif self.online and now - self._acked_at > self.params.center_silence_s:
            self._go_offline(f"no answer for {now - self._acked_at:.0f} s")
        if self._token and now >= self._next_ack:
            self._request_ack(now)
        if self.online and len(self.buffer):
            self._flush(dt)

    # ------------------------------------------------------------------ the loop
    def step(self, now: float, dt: float) -> None:
        """One tick: let the body move for ``dt``, take new paths, tend the link, run the task state machine."""
        self.driver.advance(dt)
        self._now = now
        self.poll()
        self._tend_link(now, dt)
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
        level = logging.WARNING if self.link.outages or len(self.buffer) or self.buffer.dropped else logging.INFO
        log.log(level, "%s: link summary: last_seq=%d still_buffered=%d dropped=%d %s", self.robot_id,
                self.core.last_scan_seq, len(self.buffer), self.buffer.dropped, self.link)
        if self._owns_buffer:
            self.buffer.close()
