"""``asyncscan run``: a whole simulated mission, distributed (processes over Zenoh) or lockstep."""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from center.core.methods import AVAILABLE_METHODS, method_overrides, unavailable

from .config import load_toml
from .errors import UsageError

RUN_SECTIONS = ("mission", "exploration", "reconstruction", "agent", "sim")


def _load_run_config(path: str | None) -> dict[str, Any]:
    return load_toml(path, RUN_SECTIONS)


def _scene(args: argparse.Namespace) -> Any:
    from sim_agents.scenes import Scene, SceneError, generate_scene

    if args.scene:
        try:
            return Scene.load(Path(args.scene))
        except (SceneError, OSError) as exc:
            raise UsageError(f"cannot load scene {args.scene}: {exc}") from None
    return generate_scene(args.scene_size, args.seed)


def _mission_id(args: argparse.Namespace, scene: Any) -> str:
    if args.mission_id:
        from protocol import ProtocolError, keys

        try:
            return keys.check_id(args.mission_id, "mission id")
        except ProtocolError as exc:
            raise UsageError(exc.detail) from None
    stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
    name = "".join(c if c.isalnum() or c in "-_" else "-" for c in scene.name)[:24]
    return f"{args.method}-{name}-s{args.seed}-{stamp}"


def _summary_line(metrics: dict[str, Any], out_dir: Path) -> str:
    frac = metrics.get("explored_fraction")
    explored = f", explored {100 * frac:.1f} %" if frac is not None else ""
    line = (f"mission {metrics['mission_id']}: {metrics['state']} ({metrics.get('end_reason')}) — "
            f"T-C {metrics['t_c_min']:.1f} min, D-C {metrics['d_c_m']:.1f} m, D-LB {metrics['d_lb']:.3f}, "
            f"T-LB {metrics['t_lb']:.3f}{explored}\n  outputs in {out_dir}/ (metrics.json, map.png, events.jsonl)")
    warning = stall_warning(metrics)
    return line + (f"\n{warning}" if warning else "")


STALL_WARN_SHARE = 0.05
"""A distributed run warns of its center's stalls once they add up to this share of its mission time."""


def stall_warning(metrics: dict[str, Any]) -> str | None:
    """A distributed run whose center fell behind its robots says so, and what to do about it: its T-C and
    T-LB measure this machine's CPU, not the planner (robots that ran out of tasks waited for a center
    busy fusing a backlog of scans). Stalls under ``STALL_WARN_SHARE`` of the mission's time pass unremarked."""
    stalls = metrics.get("center_stalls") or {}
    mission_s = 60.0 * float(metrics.get("t_c_min") or 0.0)
    if metrics.get("mode") != "distributed" or not stalls.get("count") \
            or stalls.get("seconds", 0.0) < STALL_WARN_SHARE * mission_s:
        return None
    scale = metrics.get("time_scale")
    lower = f" (it ran at {scale:g}x; try --time-scale {max(scale / 2, 1.0):g})" if scale else ""
    return (f"warning: the center fell behind the robots {stalls['count']} time(s), "
            f"{stalls['seconds']:.0f} simulated seconds in all: this machine did not keep up with the time scale"
            f"{lower}; the robots waited for it, so T-C and T-LB are worse than the planner's "
            "(`--lockstep` runs on a virtual clock that waits for the center)")


def run_command(args: argparse.Namespace) -> int:
    config = _load_run_config(args.config)
    if args.method not in AVAILABLE_METHODS:
        raise UsageError(unavailable(args.method))
    scene = _scene(args)
    if len(scene.start_poses) < args.robots:
        raise UsageError(f"the scene has {len(scene.start_poses)} start poses, fewer than --robots {args.robots}")
    mission_id = _mission_id(args, scene)
    out_dir = Path(args.out) / mission_id
    if args.lockstep:
        return _run_lockstep(args, config, scene, mission_id, out_dir)
    return _run_distributed(args, config, scene, mission_id, out_dir)


# ---------------------------------------------------------------------------- lockstep
def _run_lockstep(args: argparse.Namespace, config: dict[str, Any], scene: Any, mission_id: str,
                  out_dir: Path) -> int:
    from sim_agents.lockstep import LockstepConfig, run_lockstep

    try:
        cfg = LockstepConfig(robots=args.robots, seed=args.seed, method=args.method,
                             mission={"assigner": args.assigner, **config.get("mission", {})},
                             reconstruction=config.get("reconstruction", {}), exploration=config.get("exploration", {}),
                             agent=config.get("agent", {}), sim=config.get("sim", {}))
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    bar = None if args.no_progress else _Bar()
    try:
        result = run_lockstep(scene, cfg, mission_id, out_dir, bar.update_core if bar else None,
                              max_sim_s=args.max_sim_minutes * 60.0)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    finally:
        if bar:
            bar.close()
    print(_summary_line(result.metrics, out_dir))
    return 0 if result.metrics["terminated"] else 1


class _Bar:
    """tqdm bar of explored area (percent), with tasks done and simulated time."""

    def __init__(self) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=100.0, unit="%", desc="explored", bar_format=(
            "{desc} {percentage:5.1f}%|{bar}| {postfix} [{elapsed}]"), dynamic_ncols=True)

    def update(self, explored: float | None, tasks_done: int, tasks_total: int, sim_s: float, state: str) -> None:
        value = 100.0 * (explored or 0.0)
        self.bar.n = min(100.0, value)
        self.bar.set_postfix_str(f"tasks {tasks_done}/{tasks_total}, sim {sim_s / 60:.1f} min, {state}", refresh=False)
        self.bar.refresh()

    def update_core(self, core: Any) -> None:
        from center.core.views import mission_view

        v = mission_view(core)
        self.update(v["explored_fraction"], v["tasks_done"], v["tasks_total"], v["sim_time_s"], v["state"])

    def close(self) -> None:
        self.bar.close()


# ---------------------------------------------------------------------------- distributed
def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def _get_json(url: str, timeout: float = 1.0) -> dict[str, Any] | None:
    try:
        with urllib.request.urlopen(url, timeout=timeout) as resp:  # noqa: S310 - loopback only
            return json.loads(resp.read())
    except (urllib.error.URLError, OSError, json.JSONDecodeError, TimeoutError):
        return None


def _interrupt(*_: Any) -> None:
    raise KeyboardInterrupt


def _run_distributed(args: argparse.Namespace, config: dict[str, Any], scene: Any, mission_id: str,
                     out_dir: Path) -> int:
    from sim_agents.evaluation import reachable_free_area

    # Ctrl-C and `docker stop` / systemd's SIGTERM stop the mission cleanly, even when the process was
    # started with SIGINT ignored (a shell's background job, nohup): Python only maps SIGINT to
    # KeyboardInterrupt when it inherits the default disposition
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)

    for port, what in ((args.zenoh_port, "--zenoh-port"), (args.api_port, "--api-port")):
        if not _port_free(port):
            raise UsageError(f"port {port} ({what}) is already in use on 127.0.0.1")
    out_dir.mkdir(parents=True, exist_ok=True)
    scene_dir = Path(args.scene) if args.scene else out_dir / "scene"
    if not args.scene:
        scene.save(scene_dir)
    gt_path = out_dir / "ground_truth.npz"
    reachable_free_area(scene).save(gt_path)
    settings = {"mission_params": config.get("mission", {}), "exploration_params": config.get("exploration", {}),
                "reconstruction_params": config.get("reconstruction", {})}
    for key, value in method_overrides(args.method).items():
        settings["mission_params"].setdefault(key, value)
    settings["mission_params"].setdefault("assigner", args.assigner)
    settings_path = out_dir / "center_settings.json"
    settings_path.write_text(json.dumps(settings, indent=2))
    endpoint = f"tcp/127.0.0.1:{args.zenoh_port}"
    epoch = time.time() + 4.0
    common = ["--time-scale", str(args.time_scale), "--epoch", repr(epoch)]
    py = [sys.executable, "-m", "asyncscan"] + (["-v"] if args.verbose else [])
    center_cmd = py + ["center", "--mission-id", mission_id, "--listen", endpoint, "--api-port", str(args.api_port),
                       "--data-dir", str(args.out), "--expected-robots", str(args.robots), "--method", args.method,
                       "--robot-ids", ",".join(f"r{i}" for i in range(args.robots)),
                       "--ground-truth", str(gt_path), "--max-sim-minutes", str(args.max_sim_minutes),
                       "--config", str(settings_path), "--exit-with-parent", *common]
    logs = out_dir / "logs"
    logs.mkdir(exist_ok=True)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    procs: list[subprocess.Popen[bytes]] = []
    center = subprocess.Popen(center_cmd, stdout=open(logs / "center.log", "wb"), stderr=subprocess.STDOUT, env=env)  # noqa: SIM115
    procs.append(center)
    for i in range(args.robots):
        agent_cmd = py + ["agent", "--robot-id", f"r{i}", "--mission-id", mission_id, "--connect", endpoint,
                          "--scene", str(scene_dir), "--start-index", str(i), "--seed", str(args.seed * 1000 + i),
                          "--buffer-dir", str(out_dir / "buffers"),
                          "--exit-with-parent", *common] + (["--config", args.config] if args.config else [])
        procs.append(subprocess.Popen(agent_cmd, stdout=open(logs / f"agent-r{i}.log", "wb"),  # noqa: SIM115
                                      stderr=subprocess.STDOUT, env=env))
    bar = None if args.no_progress else _Bar()
    url = f"http://127.0.0.1:{args.api_port}/mission"
    interrupted = False
    try:
        while center.poll() is None:
            view = _get_json(url)
            if view is not None and bar is not None:
                bar.update(view["explored_fraction"], view["tasks_done"], view["tasks_total"], view["sim_time_s"],
                           view["state"])
            for p in procs[1:]:
                if p.poll() not in (None, 0):
                    print(f"warning: agent process {p.args[p.args.index('--robot-id') + 1]} exited "
                          f"with {p.returncode}; see {logs}", file=sys.stderr)
                    procs.remove(p)
            time.sleep(0.5)
    except KeyboardInterrupt:
        interrupted = True
        center.send_signal(signal.SIGINT)
        center.wait(timeout=30)
    finally:
        if bar:
            bar.close()
        for p in procs[1:]:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs[1:]:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
    metrics_path = out_dir / "metrics.json"
    if not metrics_path.is_file():
        print(f"error: the center wrote no metrics (exit code {center.returncode}); see {logs}/center.log",
              file=sys.stderr)
        return 1
    metrics = json.loads(metrics_path.read_text())
    metrics.update({"seed": args.seed, "scene": scene.name, "robots_count": args.robots, "mode": "distributed",
                    "time_scale": args.time_scale, "scene_floor_area_m2": scene.floor_area_m2()})
    metrics_path.write_text(json.dumps(metrics, indent=2) + "\n")
    print(_summary_line(metrics, out_dir))
    if interrupted:
        return 130
    return 0 if metrics.get("terminated") else 1
