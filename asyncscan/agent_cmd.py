"""``asyncscan agent``: one robot's agent process (simulated body or a ROS 2 robot)."""

from __future__ import annotations

import argparse
import importlib.util
import logging
import signal
import sys
import threading
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from protocol import ProtocolError, keys

from .config import load_toml
from .errors import UsageError
from .lifecycle import watch_parent

log = logging.getLogger(__name__)
AGENT_SECTIONS = ("mission", "exploration", "reconstruction", "agent", "sim", "ros2")


def _start_pose(args: argparse.Namespace, scene: Any, index: int | None) -> tuple[float, float, float]:
    """``--start-pose``, else the scene's start pose ``--start-index`` (default: the claimed number, or 0)."""
    if args.start_pose:
        try:
            x, y, theta = (float(v) for v in args.start_pose.split(","))
        except ValueError:
            raise UsageError(f"--start-pose must be X,Y,THETA, not {args.start_pose!r}") from None
        return x, y, theta
    if args.start_index is not None:
        index = args.start_index
    index = index or 0
    if not 0 <= index < len(scene.start_poses):
        raise UsageError(f"start pose {index} out of range: the scene has {len(scene.start_poses)} start poses "
                         "(run fewer agents, or pass --start-pose X,Y,THETA)")
    return tuple(float(v) for v in scene.start_poses[index])  # type: ignore[return-value]


def _check_ros2_available() -> None:
    """Fail before any network work when ROS 2 is not sourced (exit 2, one line)."""
    if importlib.util.find_spec("rclpy") is None:
        raise UsageError("--driver ros2 needs rclpy, which is not importable: source ROS 2 first "
                         "(e.g. `source /opt/ros/jazzy/setup.bash`) in a shell whose Python matches it")


def build_driver(args: argparse.Namespace, config: dict[str, Any], robot_id: str, index: int | None = None) -> Any:
    """The robot body: ``index`` is the claimed number of ``--robot-id auto`` (start pose, seed offset)."""
    if args.driver == "ros2":
        _check_ros2_available()
        from agent.drivers.ros2 import Ros2Error, connect_ros2_driver
        from agent.drivers.ros2_params import Ros2Params

        try:
            params = Ros2Params.from_dict(config.get("ros2", {}))
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        try:
            return connect_ros2_driver(robot_id, params)
        except Ros2Error as exc:
            raise UsageError(str(exc)) from None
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
        if sim_params.body.robot_contacts:
            log.warning("sim.body.robot_contacts has no effect in an agent process of its own: its body does "
                        "not see the other robots' bodies (lockstep runs make them solid)")
        seed = args.seed + (index or 0)
        return SimDriver(scene, _start_pose(args, scene, index), sim_params, seed=seed)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _buffer_file(args: argparse.Namespace, robot_id: str) -> Path:
    import tempfile

    folder = Path(args.buffer_dir) if args.buffer_dir else Path(tempfile.gettempdir()) / "asyncscan-buffers"
    return folder / f"{args.mission_id}-{robot_id}.sqlite"


def agent_command(args: argparse.Namespace) -> int:
    from agent.robot_id import AUTO, ClaimError, claim_robot_id

    auto = args.robot_id == AUTO
    try:
        if not auto:
            keys.check_id(args.robot_id, "robot id")
        keys.check_id(args.mission_id, "mission id")
    except ProtocolError as exc:
        raise UsageError(exc.detail) from None
    config = load_toml(args.config, AGENT_SECTIONS)
    from agent.buffer import ScanBuffer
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
    if args.driver == "ros2":
        _check_ros2_available()
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    if args.exit_with_parent:
        watch_parent(stop)
    with ExitStack() as resources:  # closed in reverse: node, driver, claim, transport
        driver = None if auto else build_driver(args, config, args.robot_id)
        if driver is not None:
            resources.callback(driver.close)
        transport = ZenohTransport(options)
        resources.callback(transport.close)
        robot_id, index = args.robot_id, None
        if auto:
            try:
                claim = claim_robot_id(transport, args.mission_id, stop=stop)
            except ClaimError as exc:
                print(f"asyncscan agent: error: {exc}", file=sys.stderr)
                return 1
            resources.callback(claim.close)
            robot_id, index = claim.robot_id, claim.index
            print(f"asyncscan agent: claimed robot id {robot_id}", flush=True)
            driver = build_driver(args, config, robot_id, index)
            resources.callback(driver.close)
        buffer = ScanBuffer(_buffer_file(args, robot_id), max_bytes=int(agent_params.buffer_max_mb * 1024 * 1024),
                            max_items=agent_params.buffer_max_scans, run_tag=repr(clock.epoch))
        resources.callback(buffer.close)
        node = AgentNode(args.mission_id, robot_id, driver, transport, agent_params, buffer=buffer,
                         background_queries=True)
        resources.callback(node.close)
        node.start()
        log.info("agent %s up (mission %s)", robot_id, args.mission_id)
        node.run(clock, stop)
    return 0
