"""Fixtures for the agent tests: the two-room scene and a simulated driver in it."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from agent.core import AgentCore
from agent.drivers.sim import SimDriver
from agent.params import AgentParams
from protocol import Message
from sim_agents.params import SimParams
from sim_agents.scenes import Scene, two_room_scene


@pytest.fixture(scope="session")
def two_rooms() -> Scene:
    """The tiny reference scene: two rooms, one doorway at x=4, y in [2, 3]."""
    return two_room_scene(samples_per_object=200)


class Outbox:
    """Collects what an agent sends, by leaf."""

    def __init__(self) -> None:
        self.sent: list[tuple[str, Message]] = []

    def __call__(self, leaf: str, message: Message) -> None:
        self.sent.append((leaf, message))

    def of(self, kind: str) -> list[Message]:
        return [m for _, m in self.sent if getattr(m, "type", None) == kind]


@pytest.fixture
def make_agent(two_rooms: Scene) -> Callable[..., tuple[AgentCore, SimDriver, Outbox]]:
    def build(pose: tuple[float, float, float] = (0.8, 4.2, 0.0), **params: float) -> tuple[AgentCore, SimDriver, Outbox]:
        driver = SimDriver(two_rooms, pose, SimParams(), seed=1)
        out = Outbox()
        agent = AgentCore("m", "r0", driver, out, AgentParams(**params))
        return agent, driver, out

    return build


def run_for(agent: AgentCore, driver: SimDriver, seconds: float, dt: float = 0.1, t0: float = 0.0) -> float:
    """Step the agent like the lockstep loop does; returns the final time."""
    t = t0
    for _ in range(int(round(seconds / dt))):
        t += dt
        driver.advance(dt)
        agent.step(t)
    return t
