"""Fixtures for integration tests: a whole distributed mission (``asyncscan run``) as a subprocess."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

LIGHT_CONFIG = """
[sim.head_camera]
width = 160
height = 120
[sim.hand_camera]
width = 160
height = 120
"""
"""Quarter-resolution cameras: five processes stay within what two cores can simulate and fuse in time."""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class RunningMission:
    """A started ``asyncscan run``: its process, where its API answers, where it writes."""

    proc: subprocess.Popen[bytes]
    mission_id: str
    api_url: str
    zenoh_port: int
    out_dir: Path
    log_path: Path

    def log(self) -> str:
        """The run's output, then the end of the center's log (where a crash shows)."""
        text = self.log_path.read_text(errors="replace")
        center = self.out_dir / "logs" / "center.log"
        if center.is_file():
            text += "\n--- center.log (end) ---\n" + center.read_text(errors="replace")[-3000:]
        return text

    def wait_for_api(self, timeout_s: float = 90.0) -> dict[str, object]:
        """Poll ``/mission`` until it answers (the center starts after the scene is generated)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"asyncscan run exited with {self.proc.returncode}:\n{self.log()[-3000:]}")
            try:
                return dict(httpx.get(f"{self.api_url}/mission", timeout=2.0).raise_for_status().json())
            except httpx.HTTPError:
                time.sleep(0.3)
        raise AssertionError(f"the API at {self.api_url} did not answer in {timeout_s:.0f} s:\n{self.log()[-3000:]}")

    def stop(self, timeout_s: float = 40.0) -> int | None:
        """SIGINT, as a user's Ctrl-C (the run forwards it to the center and the agents); then SIGKILL."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
        return self.proc.returncode


@pytest.fixture
def distributed_mission(tmp_path: Path) -> Iterator[Callable[..., RunningMission]]:
    """``distributed_mission(robots=4, ...)``: start ``asyncscan run`` on free ports; stopped at teardown."""
    started: list[RunningMission] = []

    def start(robots: int = 4, scene_size: str = "small", seed: int = 1, time_scale: float = 6.0,
              mission_id: str = "itest", max_sim_minutes: float = 40.0, extra: tuple[str, ...] = ()) -> RunningMission:
        zport, aport = free_port(), free_port()
        config = tmp_path / "light.toml"
        config.write_text(LIGHT_CONFIG)
        cmd = [sys.executable, "-m", "asyncscan", "run", "--scene-size", scene_size, "--seed", str(seed),
               "--robots", str(robots), "--time-scale", str(time_scale), "--out", str(tmp_path),
               "--mission-id", mission_id, "--zenoh-port", str(zport), "--api-port", str(aport), "--no-progress",
               "--max-sim-minutes", str(max_sim_minutes), "--config", str(config), *extra]
        log_path = tmp_path / f"run-{mission_id}.log"
        with open(log_path, "wb") as log:
            # started with SIGINT ignored, as a shell's background job or nohup starts it: Ctrl-C (``stop``)
            # must still stop it cleanly
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                                    preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
        mission = RunningMission(proc, mission_id, f"http://127.0.0.1:{aport}", zport, tmp_path / mission_id, log_path)
        started.append(mission)
        return mission

    yield start
    for mission in started:
        mission.stop()
