"""Fixtures for center tests: the two-room scene and a mission stepped by hand.

The mission is the lockstep runner's own ``LockstepWorld`` (the real center service, agents and
simulated bodies on the in-memory bus), so tests can look at it between steps.
"""

from __future__ import annotations

import pytest

from sim_agents.lockstep import LockstepConfig, LockstepWorld, build_lockstep
from sim_agents.scenes import Scene, two_room_scene

QUARTER_CAMERAS = {"head_camera": {"width": 160, "height": 120}, "hand_camera": {"width": 160, "height": 120}}
"""Mission-logic tests need the maps, not full-size depth images (a quarter of the pixels)."""


@pytest.fixture(scope="session")
def two_rooms() -> Scene:
    """The tiny reference scene: two rooms, one doorway at x=4, y in [2, 3]."""
    return two_room_scene(samples_per_object=200)


@pytest.fixture
def mini_mission(two_rooms: Scene):
    """``mini_mission(robots, exploration=None, **mission_params)``: mission "m" in the two-room scene, robots
    r0..r{n-1}; ``exploration`` overrides ``ExplorationParams`` fields."""
    worlds: list[LockstepWorld] = []

    def build(robots: int = 2, exploration: dict | None = None, **params) -> LockstepWorld:
        world = build_lockstep(two_rooms, LockstepConfig(robots=robots, mission=params, sim=QUARTER_CAMERAS,
                                                         exploration=exploration or {}), "m")
        worlds.append(world)
        return world

    yield build
    for world in worlds:
        world.close()
