"""Soak runs: many robots scanning at their normal rate for a long time; does the center keep up?

Two kinds, both measured the same way (``SoakResult``):

- ``lockstep_soak``: N simulated agents with the center in one process on the virtual clock;
- ``distributed_soak``: ``asyncscan center`` and N ``asyncscan agent`` processes over Zenoh on loopback,
  in real (scaled) time, the center's memory read from ``/proc``.

"Dropped" counts every scan that was produced and never integrated: gaps in a robot's sequence numbers,
the tail an agent sent that the center never got, scans an agent's buffer threw away, and rejected
messages. The figures are printed by ``benchmarks/bench_soak.py``; a short distributed soak runs in the
test suite.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

LIGHT_SIM = {"head_camera": {"width": 160, "height": 120}, "hand_camera": {"width": 160, "height": 120}}
"""Quarter-resolution cameras, for soaks on small machines."""


@dataclass
class SoakResult:
    mode: str
    robots: int
    sim_s: float
    wall_s: float
    scans: int
    scans_per_s: float
    """Scans integrated by the center per wall second."""
    dropped: int
    queue_depth_max: int
    rss_start_mb: float
    """After the warm-up (the first simulated minute, or a fifth of the run if shorter)."""
    rss_end_mb: float
    rss_peak_mb: float
    state: str
    details: dict[str, Any] = field(default_factory=dict)
    rss_mid_mb: float = float("nan")
    """Half way through the run: the maps are mostly built by then, so growth after it would be a leak."""
    maps_start_mb: float = float("nan")
    """What the maps held when ``rss_start_mb`` was read (``MissionCore.memory_mb``)."""
    maps_end_mb: float = float("nan")

    @property
    def rss_growth_pct(self) -> float:
        return 100.0 * (self.rss_end_mb - self.rss_start_mb) / max(self.rss_start_mb, 1e-9)

    @property
    def rss_second_half_growth_pct(self) -> float:
        return 100.0 * (self.rss_end_mb - self.rss_mid_mb) / max(self.rss_mid_mb, 1e-9)

    @property
    def rss_beyond_maps_growth_pct(self) -> float:
        """Growth of the RSS the maps do not explain: the maps grow with the scanned surface by design, what
        else grows would be a leak."""
        start = self.rss_start_mb - self.maps_start_mb
        return 100.0 * ((self.rss_end_mb - self.maps_end_mb) - start) / max(start, 1e-9)

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "rss_growth_pct": self.rss_growth_pct,
                "rss_second_half_growth_pct": self.rss_second_half_growth_pct,
                "rss_beyond_maps_growth_pct": self.rss_beyond_maps_growth_pct}

    @property
    def unaccounted_agents(self) -> int:
        """Agent processes whose exit summary is missing (distributed soak): ``dropped`` cannot count what
        they still held, so a zero there is a lower bound."""
        reporting = self.details.get("agents_reporting")
        return 0 if reporting is None else max(0, self.robots - int(reporting))

    def lines(self) -> list[str]:
        return [
            f"{self.mode} soak: {self.robots} robots, {self.sim_s / 60:.1f} simulated min in {self.wall_s:.0f} s wall "
            f"(mission {self.state})",
            f"  scans integrated {self.scans} ({self.scans_per_s:.1f} /s wall), dropped scans {self.dropped}"
            + (f" — {self.unaccounted_agents} agent(s) printed no link summary: their unsent tail is unknown"
               if self.unaccounted_agents else ""),
            f"  center queue depth max {self.queue_depth_max}",
            f"  RSS start {self.rss_start_mb:.0f} MB, end {self.rss_end_mb:.0f} MB, peak {self.rss_peak_mb:.0f} MB, "
            f"growth {self.rss_growth_pct:+.1f} % (over the second half: {self.rss_mid_mb:.0f} -> "
            f"{self.rss_end_mb:.0f} MB, {self.rss_second_half_growth_pct:+.1f} %)",
            f"  maps {self.maps_start_mb:.0f} -> {self.maps_end_mb:.0f} MB; RSS beyond the maps "
            f"{self.rss_start_mb - self.maps_start_mb:.0f} -> {self.rss_end_mb - self.maps_end_mb:.0f} MB, growth "
            f"{self.rss_beyond_maps_growth_pct:+.1f} %",
        ]


def rss_mb(pid: int | str = "self") -> float:
    """Resident set size of a process (Linux ``/proc``), MB."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return float("nan")
    match = re.search(r"^VmRSS:\s+(\d+) kB", text, re.M)
    return int(match.group(1)) / 1024.0 if match else float("nan")


def _warmup_s(sim_s: float) -> float:
    return min(60.0, sim_s / 5.0)


def _at_half(samples: list[tuple[float, float, float]], end_t: float) -> float:
    """The RSS sample nearest to half of the run."""
    if not samples:
        return float("nan")
    return min(samples, key=lambda s: abs(s[0] - end_t / 2.0))[1]


# ---------------------------------------------------------------------------- lockstep
def lockstep_soak(robots: int = 32, sim_s: float = 600.0, size: str = "large", seed: int = 0,
                  sim: dict[str, Any] | None = None, dt: float = 0.2) -> SoakResult:
    """``robots`` agents in lockstep for ``sim_s`` simulated seconds (or until the mission ends)."""
    from .experiments.suite import suite_scene
    from .lockstep import LockstepConfig, build_lockstep

    scene = suite_scene(size, seed, robots)
    world = build_lockstep(scene, LockstepConfig(robots=robots, seed=seed, dt=dt, sim=sim or {}), "soak",
                           max_sim_s=sim_s + 60.0)
    core = world.core
    t0 = time.perf_counter()
    rss_start = peak = maps_start = float("nan")
    samples: list[tuple[float, float, float]] = []
    warm = _warmup_s(sim_s)
    while not core.done and world.t < sim_s:
        world.step()
        if world.steps % 25 == 0:
            now, maps = rss_mb(), core.memory_mb()["maps"]
            samples.append((world.t, now, maps))
            peak = now if peak != peak else max(peak, now)
            if rss_start != rss_start and world.t >= warm:
                rss_start, maps_start = now, maps
    wall = time.perf_counter() - t0
    rss_end = rss_mb()
    c = core.counters
    tail = sum(max(0, n.core.last_scan_seq - core.robots[n.robot_id].scans.highest) for n in world.nodes
               if n.robot_id in core.robots)
    missing = sum(r.scans.missing for r in core.robots.values())
    buffered_drop = sum(n.buffer.dropped for n in world.nodes)
    result = SoakResult("lockstep", robots, world.t, wall, c.scans, c.scans / max(wall, 1e-9),
                        missing + tail + buffered_drop + c.rejected, world.service.max_inbox_depth,
                        rss_start if rss_start == rss_start else rss_end, rss_end, max(peak, rss_end), str(core.state),
                        {"missing": missing, "tail": tail, "buffer_dropped": buffered_drop, "rejected": c.rejected,
                         "duplicates": c.duplicates, "planning": core.planning.summary(),
                         "rss_samples": samples[:: max(1, len(samples) // 20)]},
                        rss_mid_mb=_at_half(samples, world.t), maps_start_mb=maps_start,
                        maps_end_mb=core.memory_mb()["maps"])
    world.close()
    return result


# ---------------------------------------------------------------------------- distributed
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _get_json(url: str) -> dict[str, Any] | None:
    try:
        with urllib.request.urlopen(url, timeout=5.0) as resp:  # noqa: S310 - loopback only
            return json.loads(resp.read())
    except (OSError, ValueError):
        return None


def _interrupt(procs: list[subprocess.Popen[bytes]], timeout_s: float = 30.0) -> None:
    """SIGINT to every running process (a clean stop), SIGKILL to the group of any still there after."""
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc in procs:
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


_SUMMARY = re.compile(r"(?P<robot>\S+): link summary: last_seq=(?P<seq>\d+) still_buffered=(?P<left>\d+) "
                      r"dropped=(?P<dropped>\d+)")


def distributed_soak(agents: int = 16, sim_s: float = 600.0, size: str = "large", seed: int = 0,
                     time_scale: float = 1.0, light: bool = True, out_dir: Path | None = None,
                     sample_s: float = 2.0, center_config: Path | None = None) -> SoakResult:
    """``asyncscan center`` + ``agents`` agent processes for ``sim_s`` simulated seconds (or the mission end).

    ``center_config`` is handed to the center (``--config``), e.g. a reconstruction profile that keeps a
    16-robot mission going past the point where a default one has scanned the whole scene."""
    import tempfile

    from .experiments.suite import suite_scene

    out = Path(out_dir) if out_dir else Path(tempfile.mkdtemp(prefix="asyncscan-soak-"))
    out.mkdir(parents=True, exist_ok=True)
    logs = out / "logs"
    logs.mkdir(exist_ok=True)
    scene = suite_scene(size, seed, agents)
    scene_dir = out / "scene"
    scene.save(scene_dir)
    config = out / "agent.toml"
    cams = LIGHT_SIM if light else {}
    config.write_text("".join(f"[sim.{cam}]\nwidth = {v['width']}\nheight = {v['height']}\n" for cam, v in cams.items()))
    mission = "soak"
    zport, aport = _free_port(), _free_port()
    endpoint = f"tcp/127.0.0.1:{zport}"
    epoch = time.time() + 8.0 + 0.5 * agents  # every process imported and connected before t = 0
    timing = ["--time-scale", str(time_scale), "--epoch", repr(epoch)]
    py = [sys.executable, "-m", "asyncscan"]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    ids = [f"r{i}" for i in range(agents)]
    center_cmd = py + ["center", "--mission-id", mission, "--listen", endpoint, "--api-port", str(aport),
                       "--data-dir", str(out), "--expected-robots", str(agents), "--robot-ids", ",".join(ids),
                       "--max-sim-minutes", str(sim_s / 60.0 + 5.0), *timing,
                       *(["--config", str(center_config)] if center_config is not None else [])]
    procs: list[subprocess.Popen[bytes]] = []

    def spawn(cmd: list[str], name: str) -> subprocess.Popen[bytes]:
        with open(logs / f"{name}.log", "wb") as fh:
            proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env, start_new_session=True)
        procs.append(proc)
        return proc

    center = spawn(center_cmd, "center")
    agent_procs = [spawn(py + ["-v", "agent", "--robot-id", rid, "--mission-id", mission, "--connect", endpoint,
                               "--scene", str(scene_dir), "--start-index", str(i), "--seed", str(seed * 1000 + i),
                               "--config", str(config), "--buffer-dir", str(out / "buffers"), *timing], f"agent-{rid}")
                   for i, rid in enumerate(ids)]
    sim_now = lambda: (time.time() - epoch) * time_scale  # noqa: E731
    rss_start = peak = maps_start = float("nan")
    samples: list[tuple[float, float, float]] = []
    view: dict[str, Any] | None = None
    try:
        while time.time() < epoch:
            if center.poll() is not None:
                raise RuntimeError(f"the center exited early; see {logs}/center.log")
            time.sleep(0.5)
        wall0 = time.monotonic()
        warm = _warmup_s(sim_s)
        while sim_now() < sim_s and center.poll() is None:
            now = rss_mb(center.pid)
            if now != now:
                break
            view = _get_json(f"http://127.0.0.1:{aport}/mission") or view
            maps = float((view or {}).get("memory_mb", {}).get("maps", float("nan")))
            samples.append((sim_now(), now, maps))
            peak = now if peak != peak else max(peak, now)
            if rss_start != rss_start and sim_now() >= warm and maps == maps:  # once the API has answered
                rss_start, maps_start = now, maps
            if view is not None and view.get("state") in ("finished", "aborted", "failed"):
                break
            time.sleep(sample_s)
        wall = time.monotonic() - wall0
        ended = view is not None and view.get("state") in ("finished", "aborted", "failed")
        sim_end = float(view.get("mission_time_s", sim_now())) if ended and view else min(sim_now(), sim_s)
        _interrupt(agent_procs)  # the agents stop first: whatever they sent is in the center by now
        deadline = time.monotonic() + 60
        metrics = None
        stable_since, last_count = time.monotonic(), -1
        while time.monotonic() < deadline and center.poll() is None:  # until the center drained its inbox
            got = _get_json(f"http://127.0.0.1:{aport}/metrics")
            if got is not None:
                metrics = got
                if got["messages"]["scans"] != last_count:
                    stable_since, last_count = time.monotonic(), got["messages"]["scans"]
                elif time.monotonic() - stable_since >= 3.0:
                    break
            time.sleep(0.5)
        rss_end = rss_mb(center.pid)
        if rss_end != rss_end:  # the center has ended (the mission finished): its last sample
            rss_end = samples[-1][1] if samples else float("nan")
    finally:
        _interrupt(procs)
    if metrics is None:
        metrics = json.loads((out / mission / "metrics.json").read_text())
    sent = {}
    buffer_dropped = left = 0
    for rid in ids:
        for match in _SUMMARY.finditer((logs / f"agent-{rid}.log").read_text(errors="replace")):
            sent[match.group("robot")] = int(match.group("seq"))
            buffer_dropped += int(match.group("dropped"))
            left += int(match.group("left"))
    highest = {r["id"]: r.get("scan_seq", -1) for r in metrics["robots"]}
    tail = sum(max(0, seq - max(highest.get(rid, 0), 0)) for rid, seq in sent.items())
    missing = sum(r.get("scans_missing", 0) for r in metrics["robots"])
    msgs = metrics["messages"]
    dropped = missing + tail + buffer_dropped + left + msgs["rejected"]
    return SoakResult(
        "distributed", agents, sim_end, wall, msgs["scans"], msgs["scans"] / max(wall, 1e-9), dropped,
        int(msgs.get("inbox_depth_max") or 0), rss_start if rss_start == rss_start else rss_end, rss_end,
        max(peak, rss_end), str(metrics.get("state")),
        {"missing": missing, "tail": tail, "buffer_dropped": buffer_dropped, "still_buffered": left,
         "rejected": msgs["rejected"], "agents_reporting": len(sent), "duplicates": msgs.get("duplicates"),
         "planning": metrics.get("planning"), "rss_samples": samples[:: max(1, len(samples) // 20)],
         "out": str(out)},
        rss_mid_mb=_at_half(samples, sim_end), maps_start_mb=maps_start,
        maps_end_mb=float(metrics.get("memory_mb", {}).get("maps", float("nan"))),
    )
