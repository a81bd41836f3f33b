"""The mission's event log: what happened when, kept in memory and streamed to a sink (a file)."""

from __future__ import annotations

import json
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

Sink = Callable[[dict[str, Any]], None]


@dataclass
class EventLog:
    keep: int = 5000
    sink: Sink | None = None
    recent: deque[dict[str, Any]] = field(default_factory=lambda: deque(maxlen=5000))
    count: int = 0
    listeners: list[Sink] = field(default_factory=list)

    def emit(self, sim_time: float, kind: str, **data: Any) -> dict[str, Any]:
        event = {"t": round(float(sim_time), 3), "wall": round(time.time(), 3), "type": kind, **data}
        self.count += 1
        self.recent.append(event)
        if self.sink is not None:
            self.sink(event)
        for listener in list(self.listeners):
            listener(event)
        return event


def logged_task_ends(path: str) -> set[str]:
    """The tasks whose end (``task_done`` / ``task_failed``) a log written by :func:`jsonl_sink` holds: what a
    resumed center must not log again (its store may be a commit behind its log). Lines that do not parse
    (a half-written last line of a killed center) are skipped; no file: none."""
    ends: set[str] = set()
    try:
        with open(path, encoding="utf-8") as fh:
            for line in fh:
                try:
                    event = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if isinstance(event, dict) and event.get("type") in ("task_done", "task_failed") \
                        and event.get("task") is not None:
                    ends.add(str(event["task"]))
    except FileNotFoundError:
        pass
    return ends


def jsonl_sink(path: str) -> tuple[Sink, Callable[[], None]]:
    """A sink that appends one JSON object per line, flushed per event (kept if the process dies)."""
    fh = open(path, "a", encoding="utf-8")  # noqa: SIM115 - closed by the returned closer

    def write(event: dict[str, Any]) -> None:
        fh.write(json.dumps(event, default=str) + "\n")
        fh.flush()

    return write, fh.close
