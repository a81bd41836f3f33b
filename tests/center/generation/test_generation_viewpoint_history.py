"""ViewpointHistory: blocking neighbourhoods of repeatedly useless scans (paper 4.2)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from center.generation.viewpoint_history import ViewpointHistory, view_directions

VP = (1.0, 2.0, 0.8, 0.0, 0.0)


def near(dx: float = 0.0, dth: float = 0.0) -> tuple[float, float, float, float, float]:
    return (VP[0] + dx, VP[1], VP[2], VP[3] + dth, VP[4])


def test_view_directions_unit_and_up() -> None:
    d = view_directions(np.array([[0, 0, 0, 0.0, 0.0], [0, 0, 0, np.pi / 2, np.pi / 2]]))
    assert np.allclose(d[0], [1, 0, 0])
    assert np.allclose(d[1], [0, 0, 1], atol=1e-12)


def test_three_non_improving_neighbouring_scans_block_the_neighbourhood() -> None:
    h = ViewpointHistory()
    h.record(7, near(), 0.5, 0.5)
    h.record(7, near(0.1), 0.5, 0.502)
    assert h.blocked(7).shape == (0, 5)  # two strikes only
    h.record(7, near(0.0, 0.2), 0.502, 0.502)
    assert h.blocked(7).shape == (3, 5)
    cands = np.array([near(0.2), near(0.0, 0.1), near(2.0), near(0.0, 2.0)])
    assert h.is_blocked(7, cands).tolist() == [True, True, False, False]
    # other objects are unaffected
    assert not h.is_blocked(8, cands).any()


def test_scans_far_apart_or_improving_do_not_block() -> None:
    h = ViewpointHistory()
    for dx in (0.0, 1.5, 3.0):  # three useless scans, but not neighbours
        h.record(1, near(dx), 0.4, 0.4)
    assert h.blocked(1).shape == (0, 5)
    h2 = ViewpointHistory()
    for k in range(3):
        h2.record(1, near(0.05 * k), 0.4 + 0.1 * k, 0.5 + 0.1 * k)  # every scan helps
    assert h2.blocked(1).shape == (0, 5)


def test_an_improving_scan_restarts_the_count() -> None:
    h = ViewpointHistory()
    h.record(1, near(), 0.4, 0.4)
    h.record(1, near(), 0.4, 0.4)
    h.record(1, near(), 0.4, 0.6)  # helped
    h.record(1, near(), 0.6, 0.6)
    h.record(1, near(), 0.6, 0.6)
    assert h.blocked(1).shape == (0, 5)
    h.record(1, near(), 0.6, 0.6)
    assert h.blocked(1).shape == (3, 5)


def test_no_more_tasks_after_consecutive_failures() -> None:
    h = ViewpointHistory(give_up_after=4)
    for k in range(3):
        h.record(2, near(1.0 * k), 0.3, 0.3)
    assert not h.no_more_tasks(2)
    h.record(2, near(5.0), 0.3, 0.3)
    assert h.no_more_tasks(2)
    h.record(2, near(6.0), 0.3, 0.5)
    assert not h.no_more_tasks(2)
    assert not h.no_more_tasks(99)


def test_roundtrip_and_validation() -> None:
    h = ViewpointHistory(radius_m=0.4)
    for k in range(3):
        h.record(3, near(0.05 * k), 0.2, 0.2)
    h.record(4, near(), 0.1, 0.3)
    d = json.loads(json.dumps(h.to_dict()))
    h2 = ViewpointHistory.from_dict(d)
    assert h2.to_dict() == h.to_dict()
    assert np.array_equal(h2.blocked(3), h.blocked(3))
    with pytest.raises(ValueError):
        h.record(3, (1.0, 2.0, 3.0), 0.1, 0.2)
    with pytest.raises(ValueError):
        h.record(3, (1.0, 2.0, 3.0, np.nan, 0.0), 0.1, 0.2)
    with pytest.raises(ValueError):
        ViewpointHistory(strikes=0)
