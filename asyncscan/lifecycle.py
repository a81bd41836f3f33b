"""Process lifecycle helpers shared by the long-running commands."""

from __future__ import annotations

import logging
import os
import threading

log = logging.getLogger(__name__)


def watch_parent(stop: threading.Event, period_s: float = 1.0) -> threading.Thread:
    """Set ``stop`` once the process that launched us is gone (we get re-parented).

    ``asyncscan run`` starts the center and the agents with this, so that killing the launcher, even
    with SIGKILL, never leaves simulated robots running in the background.
    """
    parent = os.getppid()

    def watch() -> None:
        while not stop.wait(period_s):
            if os.getppid() != parent:
                log.warning("launching process %d is gone; stopping", parent)
                stop.set()

    thread = threading.Thread(target=watch, name="parent-watch", daemon=True)
    thread.start()
    return thread
