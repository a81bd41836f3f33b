"""Process lifecycle helpers shared by the long-running commands."""

from __future__ import annotations

import logging
import os
import sys
import threading
from typing import NoReturn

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


def exit_now(code: int) -> NoReturn:
    """End the process with ``code`` at once, without the interpreter's teardown.

    Why: twice in clean-clone CI runs a center finished its mission, wrote its report, closed its store and
    its Zenoh session, returned 0, and the process still exited with status 1 and no traceback. Open3D's
    report of buffers never freed came after, so the process ended before the interpreter had freed its
    objects: something in the native libraries' teardown (Open3D, the Zenoh runtime, torch) ended it first.
    The long-running commands write and close everything they own before they return, so nothing is lost
    by skipping that teardown, and the status is the one the command decided.
    """
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)
