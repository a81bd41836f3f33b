"""Lockstep missions: center core, agents and simulated bodies in one process on a virtual clock.

The same ``CenterService``, ``AgentNode`` and ``SimDriver`` as the distributed run, talking over the
in-memory transport, stepped in a fixed order: same seed, same scene => the same mission, bit for bit.
The experiment tables are made this way.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agent.drivers.sim import SimDriver
from agent.node import AgentNode
from agent.params import AgentParams
from center.core.events import EventLog, jsonl_sink
from center.core.methods import method_overrides
from center.core.metrics import mission_metrics
from center.core.mission import MissionCore
from center.core.params import MissionParams
from center.core.planner import ExplorationPlanner
from center.report import write_report
from center.service import CenterService
from protocol.transport import InMemoryBus

from .clock import VirtualClock
from .evaluation import reachable_free_area
from .params import SimParams
from .scenes import Scene

log = logging.getLogger(__name__)
Progress = Callable[[MissionCore], None]


@dataclass
class LockstepConfig:
    robots: int = 4
    seed: int = 0
    method: str = "ours"
    dt: float = 0.2
    mission: dict[str, Any] = field(default_factory=dict)
    exploration: dict[str, Any] = field(default_factory=dict)
    reconstruction: dict[str, Any] = field(default_factory=dict)
    agent: dict[str, Any] = field(default_factory=dict)
    sim: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.robots < 1:
            raise ValueError("robots must be >= 1")
        if not 0 < self.dt <= 1.0:
            raise ValueError("dt must be in (0, 1] simulated seconds")


@dataclass
class LockstepResult:
    metrics: dict[str, Any]
    core: MissionCore
    out_dir: Path | None
    wall_s: float
    steps: int


def method_params(method: str) -> dict[str, Any]:
    """Mission-parameter overrides that define a method (see ``center.core.methods``)."""
    return method_overrides(method)


@dataclass
class LockstepWorld:
    """One mission assembled on an in-memory bus and a virtual clock, stepped in a fixed order.

    ``run_lockstep`` drives it to the end; tests step it by hand to look at the mission mid-way.
    """

    core: MissionCore
    service: CenterService
    nodes: list[AgentNode]
    drivers: list[SimDriver]
    bus: InMemoryBus
    clock: VirtualClock
    dt: float
    t: float = 0.0
    steps: int = 0
    paths: list[Any] = field(default_factory=list)
    """Every task path the center published, in order."""

    def step(self, n: int = 1, center: bool = True) -> None:
        """``n`` steps of every agent and body, then the center (``center=False``: the center is down)."""
        for _ in range(n):
            self.steps += 1
            self.t = self.steps * self.dt
            self.clock.advance(self.dt)
            for node in self.nodes:
                node.step(self.t, self.dt)
            if center:
                self.service.pump()
                self.service.tick()

    def run_until_done(self, max_sim_s: float, progress: Progress | None = None) -> None:
        """Step until the mission is over; then the agents take the paths the center sent as it ended (a fill
        view cut by the end, ``MissionParams.recon_fill_yields``), the center no longer running."""
        while not self.core.done and self.t < max_sim_s:
            self.step()
            if progress is not None and self.steps % 25 == 0:
                progress(self.core)
        if self.core.done:
            self.step(center=False)

    def close(self) -> None:
        for node in self.nodes:
            node.close()
        self.service.close()


def build_lockstep(
    scene: Scene,
    config: LockstepConfig,
    mission_id: str = "lockstep",
    events: EventLog | None = None,
    max_sim_s: float = 7200.0,
    agent_transport: Callable[[str, Any], Any] | None = None,
) -> LockstepWorld:
    """The center, the agents and their simulated bodies of one mission, wired and started.

    ``agent_transport(robot_id, endpoint)`` may wrap a robot's bus endpoint (``sim_agents.faults``).
    """
    if len(scene.start_poses) < config.robots:
        raise ValueError(f"scene {scene.name} has {len(scene.start_poses)} start poses, {config.robots} robots asked")
    params = MissionParams.from_dict({
        "mission_id": mission_id, "method": config.method, "expected_robots": config.robots,
        "robot_ids": tuple(f"r{i}" for i in range(config.robots)),
        "max_mission_s": max_sim_s, **method_params(config.method), **config.mission,
    })
    sim_params = SimParams.from_dict(config.sim) if config.sim else SimParams()
    agent_params = AgentParams.from_dict(config.agent) if config.agent else AgentParams()
    core = MissionCore(params, planner=ExplorationPlanner(params, config.exploration), events=events,
                       reconstruction=config.reconstruction)
    truth = reachable_free_area(scene, robot_radius=sim_params.body.radius)
    core.evaluator = truth.fraction
    core.object_truth = truth.objects
    core.object_categories = truth.categories
    bus = InMemoryBus()
    clock = VirtualClock()
    service = CenterService(core, bus.endpoint(), clock.now)
    service.start()
    world = LockstepWorld(core, service, [], [], bus, clock, config.dt)
    service.path_listeners.append(world.paths.append)

    def others(i: int) -> Callable[[], np.ndarray]:
        def bodies() -> np.ndarray:
            return np.array([(*d.pose()[:2], d.robot_radius, j) for j, d in enumerate(world.drivers) if j != i])

        return bodies

    for i in range(config.robots):
        pose = tuple(float(v) for v in scene.start_poses[i])
        driver = SimDriver(scene, pose, sim_params, seed=config.seed * 1000 + i, other_bodies=others(i), priority=i)
        world.drivers.append(driver)
        endpoint = bus.endpoint() if agent_transport is None else agent_transport(f"r{i}", bus.endpoint())
        node = AgentNode(mission_id, f"r{i}", driver, endpoint, agent_params)
        node.start()
        world.nodes.append(node)
    return world


def run_lockstep(
    scene: Scene,
    config: LockstepConfig,
    mission_id: str = "lockstep",
    out_dir: Path | None = None,
    progress: Progress | None = None,
    max_sim_s: float = 7200.0,
    event_listener: Callable[[dict[str, Any]], None] | None = None,
) -> LockstepResult:
    """Run one mission to its end; write the report into ``out_dir`` if given.

    ``event_listener`` gets every mission event as it is emitted (the experiment figures are drawn from
    them; the in-memory log only keeps the most recent ones).
    """
    close_sink = None
    events = EventLog()
    if event_listener is not None:
        events.listeners.append(event_listener)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "events.jsonl").unlink(missing_ok=True)
        events.sink, close_sink = jsonl_sink(str(out_dir / "events.jsonl"))
    world = build_lockstep(scene, config, mission_id, events, max_sim_s)
    core = world.core
    t0 = time.perf_counter()
    world.run_until_done(max_sim_s + 60.0, progress)
    if not core.done:
        core.abort("lockstep time limit")
    if progress is not None:
        progress(core)
    wall = time.perf_counter() - t0
    extra = {"seed": config.seed, "scene": scene.name, "robots_count": config.robots, "method": config.method,
             "wall_s": wall, "mode": "lockstep", "scene_floor_area_m2": scene.floor_area_m2(),
             "held_behind_robots_s": round(sum(d.body.held_total_s for d in world.drivers), 1),
             "turning_in_place_s": round(sum(d.body.turning_total_s for d in world.drivers), 1),
             "camera_in_solid_frames": sum(d.camera_in_solid_frames for d in world.drivers)}
    metrics = mission_metrics(core, extra)
    if out_dir is not None:
        write_report(core, out_dir, metrics)
    if close_sink is not None:
        close_sink()
    world.close()
    return LockstepResult(metrics, core, out_dir, wall, world.steps)
