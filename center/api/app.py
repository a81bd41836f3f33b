"""The FastAPI application and a uvicorn server that runs it on a thread inside the center process."""

from __future__ import annotations

import logging
import threading
import time

import uvicorn
from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from . import live
from .deps import MissionBackend
from .routes import router

log = logging.getLogger(__name__)


def create_app(backend: MissionBackend, token: str | None = None) -> FastAPI:
    app = FastAPI(
        title="asyncscan center",
        description="Monitoring and control of an asynchronous collaborative autoscanning mission.",
        version="0.1.0",
    )
    app.state.backend = backend
    app.state.token = token
    app.state.stopping = threading.Event()  # ends the live streams, so shutdown need not wait on them
    app.include_router(router)
    app.include_router(live.router)
    app.mount("/static", StaticFiles(packages=[live.STATIC_PACKAGE]), name="static")
    return app


class ApiServer:
    """uvicorn on a background thread; ``stop`` shuts it down cleanly."""

    def __init__(self, app: FastAPI, host: str = "127.0.0.1", port: int = 8000) -> None:
        config = uvicorn.Config(app, host=host, port=port, log_level="warning", access_log=False, lifespan="off",
                                timeout_graceful_shutdown=3)
        self.app = app
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, name="api", daemon=True)
        self.host, self.port = host, port

    def start(self, timeout_s: float = 10.0) -> None:
        self.thread.start()
        deadline = time.monotonic() + timeout_s
        while not self.server.started:
            if not self.thread.is_alive():
                raise OSError(f"the API could not bind {self.host}:{self.port}")
            if time.monotonic() > deadline:
                raise TimeoutError("the API server did not start")
            time.sleep(0.02)
        log.info("API on http://%s:%d (docs at /docs)", self.host, self.port)

    def stop(self) -> None:
        stopping = getattr(self.app.state, "stopping", None)
        if stopping is not None:
            stopping.set()
        self.server.should_exit = True
        self.thread.join(timeout=5.0)
