"""``asyncscan agent``: one robot's agent process (simulated body or a ROS 2 robot)."""

from __future__ import annotations

import argparse
import logging
import signal
import threading
from pathlib import Path
from typing import Any

from protocol import ProtocolError, keys

from .config import load_toml
from .errors import UsageError
from .lifecycle import watch_parent

log = logging.getLogger(__name__)


def _start_pose(args: argparse.Namespace, scene: Any) -> tuple[float, float, float]:
    if args.start_pose:
        try:
            x, y, theta = (float(v) for v in args.start_pose.split(","))
        except ValueError:
            raise UsageError(f"--start-pose must be X,Y,THETA, not {args.start_pose!r}") from None
        return x, y, theta
    index = args.start_index if args.start_index is not None else 0
    if not 0 <= index < len(scene.start_poses):
        raise UsageError(f"--start-index {index} out of range: the scene has {len(scene.start_poses)} start poses")
    return tuple(float(v) for v in scene.start_poses[index])  # type: ignore[return-value]


def build_driver(args: argparse.Namespace, config: dict[str, Any]) -> Any:
    if args.driver == "ros2":
        raise UsageError("the ros2 driver has not landed yet (it needs rclpy and Nav2 on the robot)")
    if not args.scene:
        raise UsageError("--scene DIR is required with --driver sim")
    from agent.drivers.sim import SimDriver
    from sim_agents.params import SimParams
    from sim_agents.scenes import Scene, SceneError

    try:
        scene = Scene.load(Path(args.scene))
    except (SceneError, OSError) as exc:
        raise UsageError(f"cannot load scene {args.scene}: {exc}") from None
    try:
        sim_params = SimParams.from_dict(config.get("sim", {}))
        return SimDriver(scene, _start_pose(args, scene), sim_params, seed=args.seed)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def agent_command(args: argparse.Namespace) -> int:
    try:
        keys.check_id(args.robot_id, "robot id")
        keys.check_id(args.mission_id, "mission id")
    except ProtocolError as exc:
        raise UsageError(exc.detail) from None
    config = load_toml(args.config, ("mission", "exploration", "reconstruction", "agent", "sim"))
    from agent.node import AgentNode
    from agent.params import AgentParams
    from protocol.clock import MissionClock
    from protocol.transport import ZenohOptions, ZenohTransport

    try:
        agent_params = AgentParams.from_dict(config.get("agent", {}))
        # with a config file only explicit flags override it; without one the defaults apply
        listen = args.listen or ([] if args.zenoh_config else args._listen_default)
        connect = args.connect or ([] if args.zenoh_config else args._connect_default)
        options = ZenohOptions(mode=args.mode, listen=tuple(listen), connect=tuple(connect),
                               config_file=args.zenoh_config)
        clock = MissionClock(args.epoch, args.time_scale)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    driver = build_driver(args, config)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    if args.exit_with_parent:
        watch_parent(stop)
    transport = ZenohTransport(options)
    node = AgentNode(args.mission_id, args.robot_id, driver, transport, agent_params)
    try:
        node.start()
        log.info("agent %s up (mission %s)", args.robot_id, args.mission_id)
        node.run(clock, stop)
    finally:
        node.close()
        driver.close()
        transport.close()
    return 0
