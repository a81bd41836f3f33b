"""What a grid of oracle cameras sees of each object (a lower bound of the observable share)."""

from __future__ import annotations

import numpy as np
import pytest

from sim_agents.evaluation import observable_share
from sim_agents.scenes import Scene, two_room_scene


@pytest.fixture(scope="module")
def two_rooms_scene() -> Scene:
    return two_room_scene(samples_per_object=600)


def test_hidden_faces_keep_the_oracle_share_below_100(two_rooms_scene: Scene) -> None:
    share = observable_share(two_rooms_scene, samples=300)
    assert set(share) == set(two_rooms_scene.gt_samples)
    values = np.array(list(share.values()))
    # floor-resting bottoms and faces against walls are hidden, the rest is seen
    assert np.all(values < 99.0) and np.all(values > 40.0)


def test_a_tighter_range_sees_less(two_rooms_scene: Scene) -> None:
    wide = observable_share(two_rooms_scene, samples=300)
    low = observable_share(two_rooms_scene, samples=300, heights=(0.35,), max_range=1.0)
    assert sum(low.values()) < sum(wide.values())
