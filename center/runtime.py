"""The center process: settings -> mission core + Zenoh service + REST API + outputs on disk."""

from __future__ import annotations

import logging
import shutil
import threading
import time
from pathlib import Path
from typing import Any

from protocol.clock import MissionClock
from protocol.transport import Transport, ZenohOptions, ZenohTransport

from .api import ApiServer, create_app
from .core.evaluation import GroundTruthArea
from .core.events import EventLog, jsonl_sink, logged_task_ends
from .core.metrics import mission_metrics
from .core.mission import MissionCore, MissionState
from .core.params import MissionParams
from .core.planner import ExplorationPlanner
from .core.views import mission_view
from .malloc_tuning import trim_heap, tune_heap
from .monitor import MonitorFeed, map_grid, monitor_snapshot
from .persistence import MissionRecorder, MissionStore, ResumeError, ResumeReport, resume_mission
from .persistence.resume import resumable_state
from .report import draw_map_png, map_drawing, write_report
from .service import CenterService
from .settings import CenterSettings

log = logging.getLogger(__name__)
MAP_PNG_MIN_INTERVAL_S = 1.0
"""`GET /map.png` serves the same picture for this long (a monitor polling it does not stall the center)."""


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
        self._png_lock = threading.Lock()
        self._png: bytes | None = None
        self._png_at = 0.0

    def mission_view(self) -> dict[str, Any]:
        with self.service.lock:
            return mission_view(self.core, self.service.max_inbox_depth)

    def metrics(self) -> dict[str, Any]:
        with self.service.lock:
            m = mission_metrics(self.core, self.extra_metrics)
            m["messages"]["inbox_depth_max"] = self.service.max_inbox_depth
            return m

    def map_png(self) -> bytes:
        """The map picture, drawn at most once per ``MAP_PNG_MIN_INTERVAL_S`` whatever the request rate, and
        drawn outside the mission lock (only the copy of what it shows holds it): a quarter of a second of
        matplotlib per request would otherwise stall scan handling for every poller."""
        with self._png_lock:
            now = time.monotonic()
            if self._png is not None and now - self._png_at < MAP_PNG_MIN_INTERVAL_S:
                return self._png
            with self.service.lock:
                drawing = map_drawing(self.core)
            self._png, self._png_at = draw_map_png(drawing), now
            return self._png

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


def stored_settings(data_dir: Path, mission_id: str) -> dict[str, Any]:
    """The settings a persisted mission ran with (for ``--resume``); raises ``ResumeError``."""
    out_dir = Path(data_dir) / mission_id
    if not MissionStore.exists(out_dir):
        raise ResumeError(f"no stored mission {mission_id!r} under {data_dir} (looked for {out_dir}/mission.sqlite)")
    store = MissionStore.open_readonly(out_dir)
    try:
        resumable_state(store)
        settings = store.get_meta("settings")
    finally:
        store.close()
    if not isinstance(settings, dict):
        raise ResumeError(f"the store of mission {mission_id!r} holds no settings")
    return settings


class CenterRuntime:
    """Owns the center's resources; also the backend the REST API reads from.

    With ``resume`` the mission is rebuilt from the store in its output folder (scans replayed into the
    maps) before the center shows itself on the network; otherwise a store left there by an earlier
    mission of the same id is moved aside into ``previous-<time>/``.
    """

    def __init__(self, settings: CenterSettings, transport: Transport | None = None, resume: bool = False) -> None:
        self.settings = settings
        options = None if transport is not None else ZenohOptions(  # bad endpoints fail here, before any file
            mode=settings.zenoh_mode, listen=tuple(settings.listen), connect=tuple(settings.connect),
            config_file=str(settings.zenoh_config) if settings.zenoh_config else None,
        )
        self.out_dir = Path(settings.data_dir) / settings.mission_id
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.store: MissionStore | None = None
        self.resumed: ResumeReport | None = None
        if resume and not MissionStore.exists(self.out_dir):
            raise ResumeError(f"no stored mission in {self.out_dir}")
        if settings.persist and not resume:
            self._move_old_store()
        events_path = str(self.out_dir / "events.jsonl")
        logged_ends = logged_task_ends(events_path) if resume else set()
        sink, self._close_sink = jsonl_sink(events_path)
        self.core = build_core(settings, EventLog(sink=sink))
        if self.core.params.reconstruction:
            _ = self.core.objects.completer  # load the model now, not in the middle of the first round
        self.clock = MissionClock(settings.epoch, settings.time_scale)
        recorder = None
        if settings.persist or resume:
            self.store = MissionStore(self.out_dir, durable=settings.durable_store)
            if resume:
                self.resumed = resume_mission(self.core, self.store, self.clock(), logged_ends)
            else:
                self.store.put_meta("settings", settings.model_dump(mode="json") | {"epoch": self.clock.epoch})
                self.store.put_meta("params", self.core.params.to_dict())
                self.store.put_meta("created", time.time())
                self.store.commit()
            recorder = MissionRecorder(self.store, self.core)
        self.transport = transport or ZenohTransport(options)
        self.service = CenterService(self.core, self.transport, self.clock, recorder)
        self.api: ApiServer | None = None
        self.stop_event = threading.Event()
        self.extra_metrics: dict[str, Any] = {}
        self.backend = ServiceBackend(self.service, self.extra_metrics)

    def _move_old_store(self) -> None:
        if not MissionStore.exists(self.out_dir):
            return
        aside = self.out_dir / f"previous-{time.strftime('%Y%m%d-%H%M%S')}"
        aside.mkdir(exist_ok=True)
        for name in ("mission.sqlite", "mission.sqlite-wal", "mission.sqlite-shm", "scans"):
            if (self.out_dir / name).exists():
                shutil.move(str(self.out_dir / name), str(aside / name))
        log.warning("mission %s had a store already: moved it to %s", self.settings.mission_id, aside)

    # ------------------------------------------------------------- lifecycle
    def run(self) -> int:
        """Serve the mission until it ends (or ``stop_event``); write the report; 0 if it finished."""
        tune_heap()
        trim_stop = threading.Event()
        threading.Thread(target=self._trim_heap, args=(trim_stop,), name="heap-trim", daemon=True).start()
        self.service.start()
        if self.settings.api_enabled:
            self.api = ApiServer(create_app(self.backend, self.settings.api_token), self.settings.api_host,
                                 self.settings.api_port)
            self.api.start()
        try:
            self.service.run(self.stop_event)
        finally:
            trim_stop.set()
            self.finish()
        return 0 if self.core.state is MissionState.FINISHED else 1

    @staticmethod
    def _trim_heap(stop: threading.Event, period_s: float = 10.0) -> None:
        """Give freed heap memory back every few seconds (see ``malloc_tuning``)."""
        while not stop.wait(period_s):
            trim_heap()

    def finish(self) -> None:
        with self.service.lock:
            if not self.core.done:
                self.core.abort("center stopped")  # the store keeps it resumable (persistence.resume)
            if self.resumed is not None:
                self.extra_metrics["resumed"] = {"scans_replayed": self.resumed.scans, "replay_s": self.resumed.replay_s}
            metrics = mission_metrics(self.core, self.extra_metrics)
            metrics["messages"]["inbox_depth_max"] = self.service.max_inbox_depth
            write_report(self.core, self.out_dir, metrics)
            if self.service.recorder is not None:
                self.service.recorder.commit(force=True)
        if self.store is not None:
            self.store.close()
        self._close_sink()
        if self.api is not None:
            self.api.stop()
        self.service.close()
        self.transport.close()
        self.core.objects.tsdf.close()  # its paged blocks' files, now: the process may end without a teardown
