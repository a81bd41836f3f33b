"""How processes exchange protocol bytes: a small ``Transport`` protocol with two implementations.

``ZenohTransport`` wraps a real Zenoh session (peer on loopback by default, a router or any endpoint
when configured). ``InMemoryBus``/``InMemoryTransport`` deliver synchronously inside one process, for
lockstep missions and unit tests; the real code paths call the same interface.

Handlers run on the transport's thread (Zenoh has one dispatch thread per session): they must hand the
payload to a queue and return, never do work there.
"""

from __future__ import annotations

import json
import logging
import re
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

log = logging.getLogger(__name__)

Handler = Callable[[str, bytes], None]
LivelinessHandler = Callable[[str, bool], None]
QueryHandler = Callable[[str], bytes | None]


class Closeable(Protocol):
    def close(self) -> None: ...


class Transport(Protocol):
    """Publish/subscribe of bytes on key expressions, liveliness tokens and queryables."""

    def publish(self, key: str, payload: bytes) -> None: ...
    def subscribe(self, key_expr: str, handler: Handler) -> Closeable: ...
    def declare_liveliness(self, key: str) -> Closeable: ...
    def subscribe_liveliness(self, key_expr: str, handler: LivelinessHandler) -> Closeable: ...
    def declare_queryable(self, key: str, handler: QueryHandler) -> Closeable: ...
    def query(self, key: str, timeout_s: float = 2.0) -> list[bytes]: ...
    def close(self) -> None: ...


def key_matches(key_expr: str, key: str) -> bool:
    """Zenoh-style matching of a concrete key against an expression with ``*`` and ``**`` chunks."""
    parts = []
    for chunk in key_expr.split("/"):
        if chunk == "**":
            parts.append("(?:[^/]+(?:/[^/]+)*)?")
        elif chunk == "*":
            parts.append("[^/]+")
        else:
            parts.append(re.escape(chunk))
    pattern = "/".join(parts).replace("/(?:[^/]+(?:/[^/]+)*)?", "(?:/[^/]+)*")
    return re.fullmatch(pattern, key) is not None


@dataclass
class _Callback:
    bus: InMemoryBus
    registry: list[Any]
    entry: Any

    def close(self) -> None:
        with self.bus.lock:
            if self.entry in self.registry:
                self.registry.remove(self.entry)
        if isinstance(self.entry, tuple) and len(self.entry) == 1:  # liveliness token
            self.bus._notify_liveliness(self.entry[0], alive=False)


@dataclass
class InMemoryBus:
    """A process-local message bus shared by several ``InMemoryTransport`` endpoints."""

    lock: threading.RLock = field(default_factory=threading.RLock)
    subscribers: list[tuple[str, Handler]] = field(default_factory=list)
    tokens: list[tuple[str]] = field(default_factory=list)
    liveliness_subs: list[tuple[str, LivelinessHandler]] = field(default_factory=list)
    queryables: list[tuple[str, QueryHandler]] = field(default_factory=list)
    messages: int = 0
    bytes: int = 0

    def endpoint(self) -> InMemoryTransport:
        return InMemoryTransport(self)

    def _notify_liveliness(self, key: str, alive: bool) -> None:
        with self.lock:
            subs = list(self.liveliness_subs)
        for expr, handler in subs:
            if key_matches(expr, key):
                handler(key, alive)


class InMemoryTransport:
    """Synchronous delivery: ``publish`` calls every matching handler before it returns."""

    def __init__(self, bus: InMemoryBus) -> None:
        self.bus = bus
        self._owned: list[_Callback] = []

    def publish(self, key: str, payload: bytes) -> None:
        with self.bus.lock:
            subs = list(self.bus.subscribers)
            self.bus.messages += 1
            self.bus.bytes += len(payload)
        for expr, handler in subs:
            if key_matches(expr, key):
                handler(key, payload)

    def _register(self, registry: list[Any], entry: Any) -> _Callback:
        with self.bus.lock:
            registry.append(entry)
        cb = _Callback(self.bus, registry, entry)
        self._owned.append(cb)
        return cb

    def subscribe(self, key_expr: str, handler: Handler) -> Closeable:
        return self._register(self.bus.subscribers, (key_expr, handler))

    def declare_liveliness(self, key: str) -> Closeable:
        cb = self._register(self.bus.tokens, (key,))
        self.bus._notify_liveliness(key, alive=True)
        return cb

    def subscribe_liveliness(self, key_expr: str, handler: LivelinessHandler) -> Closeable:
        with self.bus.lock:
            present = [t[0] for t in self.bus.tokens if key_matches(key_expr, t[0])]
        cb = self._register(self.bus.liveliness_subs, (key_expr, handler))
        for key in present:
            handler(key, True)
        return cb

    def declare_queryable(self, key: str, handler: QueryHandler) -> Closeable:
        return self._register(self.bus.queryables, (key, handler))

    def query(self, key: str, timeout_s: float = 2.0) -> list[bytes]:
        with self.bus.lock:
            qs = [h for expr, h in self.bus.queryables if key_matches(expr, key) or key_matches(key, expr)]
        replies = [h(key) for h in qs]
        return [r for r in replies if r is not None]

    def close(self) -> None:
        for cb in reversed(self._owned):
            cb.close()
        self._owned.clear()


@dataclass(frozen=True)
class ZenohOptions:
    """The Zenoh flags shared by ``asyncscan center`` and ``asyncscan agent``."""

    mode: str = "peer"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    config_file: str | None = None
    multicast_scouting: bool = False

    def __post_init__(self) -> None:
        if self.mode not in ("peer", "client", "router"):
            raise ValueError(f"zenoh mode must be peer, client or router, not {self.mode!r}")
        for ep in (*self.listen, *self.connect):
            if not re.fullmatch(r"(tcp|udp|tls|quic|unixsock-stream|ws)/.+", ep):
                raise ValueError(f"bad zenoh endpoint {ep!r} (expected e.g. tcp/127.0.0.1:7447)")

    def to_config(self) -> Any:
        import zenoh

        conf = zenoh.Config.from_file(self.config_file) if self.config_file else zenoh.Config()
        if not self.config_file or self.mode != "peer":
            conf.insert_json5("mode", json.dumps(self.mode))
        if self.listen:
            conf.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        if self.connect:
            conf.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        if not self.config_file:
            conf.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
        return conf


class _ZenohHandle:
    def __init__(self, obj: Any, owner: ZenohTransport) -> None:
        self._obj = obj
        self._owner = owner

    def close(self) -> None:
        if self._obj is not None:
            try:
                self._obj.undeclare()
            except Exception as exc:  # already undeclared by session close
                log.debug("undeclare failed: %s", exc)
            self._obj = None
            if self in self._owner._handles:
                self._owner._handles.remove(self)


class ZenohTransport:
    """A real Zenoh session. Scans and paths are put with congestion control BLOCK (DROP loses bursts)."""

    def __init__(self, options: ZenohOptions | None = None) -> None:
        import zenoh

        self._zenoh = zenoh
        self.options = options or ZenohOptions()
        self.session = zenoh.open(self.options.to_config())
        self._handles: list[_ZenohHandle] = []
        self._publishers: dict[str, Any] = {}
        self._lock = threading.Lock()

    def publish(self, key: str, payload: bytes) -> None:
        with self._lock:
            pub = self._publishers.get(key)
            if pub is None:
                pub = self.session.declare_publisher(
                    key, congestion_control=self._zenoh.CongestionControl.BLOCK
                )
                self._publishers[key] = pub
        pub.put(payload)

    def _keep(self, obj: Any) -> _ZenohHandle:
        handle = _ZenohHandle(obj, self)
        self._handles.append(handle)
        return handle

    def subscribe(self, key_expr: str, handler: Handler) -> Closeable:
        def on_sample(sample: Any) -> None:
            try:
                handler(str(sample.key_expr), sample.payload.to_bytes())
            except Exception:  # a handler bug must not kill Zenoh's dispatch thread
                log.exception("subscriber handler failed on %s", sample.key_expr)

        return self._keep(self.session.declare_subscriber(key_expr, on_sample))

    def declare_liveliness(self, key: str) -> Closeable:
        return self._keep(self.session.liveliness().declare_token(key))

    def subscribe_liveliness(self, key_expr: str, handler: LivelinessHandler) -> Closeable:
        put = self._zenoh.SampleKind.PUT

        def on_sample(sample: Any) -> None:
            try:
                handler(str(sample.key_expr), sample.kind == put)
            except Exception:
                log.exception("liveliness handler failed on %s", sample.key_expr)

        return self._keep(self.session.liveliness().declare_subscriber(key_expr, on_sample, history=True))

    def declare_queryable(self, key: str, handler: QueryHandler) -> Closeable:
        def on_query(query: Any) -> None:
            try:
                reply = handler(str(query.key_expr))
                if reply is not None:
                    query.reply(key, reply)
            except Exception:
                log.exception("queryable handler failed on %s", key)

        return self._keep(self.session.declare_queryable(key, on_query))

    def query(self, key: str, timeout_s: float = 2.0) -> list[bytes]:
        out = []
        for reply in self.session.get(key, timeout=timeout_s):
            if reply.ok is not None:
                out.append(reply.ok.payload.to_bytes())
        return out

    def close(self) -> None:
        for handle in list(self._handles):
            handle.close()
        for pub in self._publishers.values():
            try:
                pub.undeclare()
            except Exception as exc:
                log.debug("publisher undeclare failed: %s", exc)
        self._publishers.clear()
        self.session.close()
