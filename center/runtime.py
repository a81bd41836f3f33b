"""The center process: settings -> mission core + Zenoh service + REST API + outputs on disk."""

from __future__ import annotations

import logging
import threading
from pathlib import Path
from typing import Any

from protocol.clock import MissionClock
from protocol.transport import Transport, ZenohOptions, ZenohTransport

from .api import ApiServer, create_app
from .core.evaluation import GroundTruthArea
from .core.events import EventLog, jsonl_sink
from .core.metrics import mission_metrics
from .core.mission import MissionCore, MissionState
from .core.params import MissionParams
from .core.planner import ExplorationPlanner
from .core.views import mission_view
from .monitor import MonitorFeed, map_grid, monitor_snapshot
from .report import render_map_png, write_report
from .service import CenterService
from .settings import CenterSettings

log = logging.getLogger(__name__)


def build_core(settings: CenterSettings, events: EventLog | None = None) -> MissionCore:
    params = MissionParams.from_dict({
        "mission_id": settings.mission_id, "method": settings.method,
        "expected_robots": settings.expected_robots, "max_mission_s": settings.max_mission_s,
        "robot_ids": tuple(settings.robot_ids),
        **settings.mission_params,
    })
    planner = ExplorationPlanner(params, settings.exploration_params)
    core = MissionCore(params, planner=planner, events=events, reconstruction=settings.reconstruction_params)
    if settings.ground_truth is not None:
        truth = GroundTruthArea.load(settings.ground_truth)
        core.evaluator = truth.fraction
        core.object_truth = truth.objects or None
        core.object_categories = truth.categories
    return core


class ServiceBackend:
    """What the REST API reads: consistent snapshots of the core, taken under the service lock."""

    def __init__(self, service: CenterService, extra_metrics: dict[str, Any] | None = None) -> None:
        self.service = service
        self.core = service.core
        self.extra_metrics = extra_metrics if extra_metrics is not None else {}
        self.feed = MonitorFeed(self.core.events)

    def mission_view(self) -> dict[str, Any]:
        with self.service.lock:
            return mission_view(self.core, self.service.max_inbox_depth)

    def metrics(self) -> dict[str, Any]:
        with self.service.lock:
            m = mission_metrics(self.core, self.extra_metrics)
            m["messages"]["inbox_depth_max"] = self.service.max_inbox_depth
            return m

    def map_png(self) -> bytes:
        with self.service.lock:
            return render_map_png(self.core)

    def objects(self) -> list[dict[str, Any]]:
        with self.service.lock:
            return self.core.objects.views()

    def monitor_snapshot(self, events_after: int = 0, trail_from: dict[str, int] | None = None) -> dict[str, Any]:
        with self.service.lock:
            return monitor_snapshot(self.core, self.feed, events_after, trail_from)

    def map_grid(self) -> dict[str, Any]:
        with self.service.lock:
            return map_grid(self.core)

    def command(self, action: str) -> str:
        return self.service.command(action)


class CenterRuntime:
    """Owns the center's resources; also the backend the REST API reads from."""

    def __init__(self, settings: CenterSettings, transport: Transport | None = None) -> None:
        self.settings = settings
        self.out_dir = Path(settings.data_dir) / settings.mission_id
        self.out_dir.mkdir(parents=True, exist_ok=True)
        sink, self._close_sink = jsonl_sink(str(self.out_dir / "events.jsonl"))
        self.core = build_core(settings, EventLog(sink=sink))
        self.clock = MissionClock(settings.epoch, settings.time_scale)
        self.transport = transport or ZenohTransport(ZenohOptions(
            mode=settings.zenoh_mode, listen=tuple(settings.listen), connect=tuple(settings.connect),
            config_file=str(settings.zenoh_config) if settings.zenoh_config else None,
        ))
        self.service = CenterService(self.core, self.transport, self.clock)
        self.api: ApiServer | None = None
        self.stop_event = threading.Event()
        self.extra_metrics: dict[str, Any] = {}
        self.backend = ServiceBackend(self.service, self.extra_metrics)

    # ------------------------------------------------------------- lifecycle
    def run(self) -> int:
        """Serve the mission until it ends (or ``stop_event``); write the report; 0 if it finished."""
        self.service.start()
        if self.settings.api_enabled:
            self.api = ApiServer(create_app(self.backend, self.settings.api_token), self.settings.api_host,
                                 self.settings.api_port)
            self.api.start()
        try:
            self.service.run(self.stop_event)
        finally:
            self.finish()
        return 0 if self.core.state is MissionState.FINISHED else 1

    def finish(self) -> None:
        with self.service.lock:
            if not self.core.done:
                self.core.abort("center stopped")
            write_report(self.core, self.out_dir, mission_metrics(self.core, self.extra_metrics))
        self._close_sink()
        if self.api is not None:
            self.api.stop()
        self.service.close()
        self.transport.close()
