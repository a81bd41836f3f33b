"""Shared, session-cached scenes so the suite generates each world only once."""

from __future__ import annotations

import pytest

from sim_agents.scenes import Scene, generate_scene, two_room_scene


@pytest.fixture(scope="session")
def two_rooms() -> Scene:
    return two_room_scene()


@pytest.fixture(scope="session")
def medium_scene() -> Scene:
    return generate_scene("medium", seed=0)


@pytest.fixture(scope="session")
def small_scene() -> Scene:
    return generate_scene("small", seed=1)
