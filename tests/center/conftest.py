"""Fixtures for center tests: the two-room scene and a mission stepped like the lockstep runner."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from agent.drivers.sim import SimDriver
from agent.node import AgentNode
from center.core.mission import MissionCore
from center.core.params import MissionParams
from center.service import CenterService
from protocol.transport import InMemoryBus
from sim_agents.clock import VirtualClock
from sim_agents.evaluation import reachable_free_area
from sim_agents.scenes import Scene, two_room_scene


@pytest.fixture(scope="session")
def two_rooms() -> Scene:
    """The tiny reference scene: two rooms, one doorway at x=4, y in [2, 3]."""
    return two_room_scene(samples_per_object=200)


@dataclass
class MiniMission:
    """Center service + simulated agents on one in-memory bus, stepped by hand."""

    core: MissionCore
    service: CenterService
    nodes: list[AgentNode]
    bus: InMemoryBus
    clock: VirtualClock
    t: float = 0.0
    dt: float = 0.2
    paths: list = field(default_factory=list)

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.t += self.dt
            self.clock.advance(self.dt)
            for node in self.nodes:
                node.step(self.t, self.dt)
            self.service.pump()
            self.service.tick()

    def run_until_done(self, max_s: float = 600.0) -> None:
        while not self.core.done and self.t < max_s:
            self.step()


@pytest.fixture
def mini_mission(two_rooms: Scene):
    def build(robots: int = 2, **params) -> MiniMission:
        core = MissionCore(MissionParams(mission_id="m", expected_robots=robots, **params))
        core.evaluator = reachable_free_area(two_rooms).fraction
        bus = InMemoryBus()
        clock = VirtualClock()
        service = CenterService(core, bus.endpoint(), clock.now)
        service.start()
        mm = MiniMission(core, service, [], bus, clock)
        service.path_listeners.append(mm.paths.append)
        drivers: list[SimDriver] = []

        def others(i: int):
            return lambda: np.array([(*d.pose()[:2], d.robot_radius) for j, d in enumerate(drivers) if j != i])

        for i in range(robots):
            pose = tuple(float(v) for v in two_rooms.start_poses[i])
            driver = SimDriver(two_rooms, pose, seed=i, other_bodies=others(i))
            drivers.append(driver)
            node = AgentNode("m", f"r{i}", driver, bus.endpoint())
            node.start()
            mm.nodes.append(node)
        return mm

    return build


def near(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    return bool(np.linalg.norm(np.asarray(a) - np.asarray(b)) <= tol)
