"""The bodies the ``Driver`` contract runs on: the simulated one and the ROS 2 one over a fake ROS side.

Each case names a reachable goal and a point inside a wall, so the contract tests need not know the
body's world. The ROS 2 case replaces only rclpy/Nav2/tf2 (``FakeRosAdapter``): ``Ros2Driver``'s
conversion code is what runs.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import pytest

from agent.drivers.base import Driver
from agent.drivers.ros2 import Ros2Driver
from agent.drivers.ros2_fake import FakeRosAdapter
from agent.drivers.ros2_params import Ros2Params
from agent.drivers.sim import SimDriver
from sim_agents.params import SimParams
from sim_agents.scenes import Scene

SMALL_CAMERAS = {"head_camera": {"width": 80, "height": 60}, "hand_camera": {"width": 80, "height": 60}}


@dataclass
class DriverCase:
    """A driver and two points of its world: one it can reach, one it cannot."""

    name: str
    driver: Driver
    goal: tuple[float, float]
    wall: tuple[float, float]
    has_arm: bool


def _sim_case(scene: Scene) -> DriverCase:
    driver = SimDriver(scene, (0.8, 4.2, 0.0), SimParams.from_dict(SMALL_CAMERAS), seed=3)
    # (2.8, 4.2) is a start pose of the two-room scene; (4.0, 4.5) is in the wall between the rooms
    return DriverCase("sim", driver, goal=(2.8, 4.2), wall=(4.0, 4.5), has_arm=True)


def _ros2_case() -> DriverCase:
    adapter = FakeRosAdapter(start=(1.0, 1.0, 0.0))
    driver = Ros2Driver(adapter, Ros2Params())
    return DriverCase("ros2", driver, goal=(3.0, 1.0), wall=(7.0, 1.0), has_arm=False)


@pytest.fixture(params=["sim", "ros2"])
def case(request: pytest.FixtureRequest, two_rooms: Scene) -> Iterator[DriverCase]:
    """Every contract test runs once per driver."""
    c = _sim_case(two_rooms) if request.param == "sim" else _ros2_case()
    yield c
    c.driver.close()


@pytest.fixture
def ros2() -> Iterator[tuple[Ros2Driver, FakeRosAdapter]]:
    """The ROS 2 driver and its fake ROS side, for tests of what the driver asks of ROS."""
    adapter = FakeRosAdapter(start=(1.0, 1.0, 0.0))
    driver = Ros2Driver(adapter, Ros2Params())
    yield driver, adapter
    driver.close()
