import numpy as np
import pytest

from center.assignment import RobotSlot
from center.assignment.travel import leg_seconds
from center.core.rebalance import Legs
from center.core.transit import transit_metres
from protocol import Mode

V_E, V_R, SW, APPROACH = 0.6, 0.2, 5.0, 1.5


def test_plain_drive_pays_one_switch_into_the_other_mode() -> None:
    d = np.array([0.0, 3.0])
    np.testing.assert_allclose(leg_seconds(d, False, False, V_E, V_R, SW, None), d / V_E)
    np.testing.assert_allclose(leg_seconds(d, False, True, V_E, V_R, SW, None), d / V_R + SW)
    np.testing.assert_allclose(leg_seconds(d, True, False, V_E, V_R, SW, None), d / V_E + SW)


def test_a_far_reconstruction_leg_is_driven_arm_tucked() -> None:
    # 10 m as a reconstructor arriving as one: 50 s crawling, or 8.5 m fast + 1.5 m slow + two switches
    tucked = 8.5 / V_E + 1.5 / V_R + 2 * SW
    assert leg_seconds(10.0, True, True, V_E, V_R, SW, APPROACH) == pytest.approx(min(50.0, tucked))
    # a short leg is not worth the two switches
    assert leg_seconds(2.0, True, True, V_E, V_R, SW, APPROACH) == pytest.approx(2.0 / V_R)
    # an explorer task never transits
    assert leg_seconds(10.0, True, False, V_E, V_R, SW, APPROACH) == pytest.approx(10.0 / V_E + SW)


@pytest.mark.parametrize("arriving", [Mode.EXPLORER, Mode.RECONSTRUCTOR])
def test_the_transit_choice_and_the_planners_legs_agree(arriving: Mode) -> None:
    """The route the mission marks as a transit is the one the tail re-assignment and the MDMTSP price
    as the cheaper: the three read the same seconds."""
    legs = Legs(V_E, V_R, SW, APPROACH)
    slot = RobotSlot("r0", np.zeros(2), Mode.RECONSTRUCTOR, 0, True, {Mode.EXPLORER: V_E, Mode.RECONSTRUCTOR: V_R},
                     transit=(APPROACH, SW))
    arr = arriving is Mode.RECONSTRUCTOR
    for length in np.linspace(0.0, 12.0, 49):
        plain = leg_seconds(length, arr, True, V_E, V_R, SW, None)
        best = float(legs.seconds(np.array(length), np.array(arr), np.array(True)))
        transits = transit_metres(float(length), arriving, V_E, V_R, APPROACH, SW) is not None
        assert transits == (best < plain - 1e-9), length
        if arr:
            assert float(slot.travel_seconds(np.array(length), Mode.RECONSTRUCTOR)) == pytest.approx(best)


def test_turn_seconds_price_the_turn_onto_the_leg_and_the_turn_to_the_heading() -> None:
    from center.assignment.travel import turn_seconds

    start, heading = np.array([[0.0, 0.0]]), np.array([0.0])  # facing east
    to = np.array([[2.0, 0.0], [-2.0, 0.0], [0.0, 0.0], [0.0, 3.0]])
    to_heading = np.array([np.pi / 2, 0.0, -np.pi / 2, np.nan])
    t = turn_seconds(start, heading, to, to_heading, 2.0)  # 2 s a radian
    # straight ahead then a quarter left; about-turn then about-turn back; no leg: a quarter right;
    # a quarter left onto the leg and any heading on arrival
    np.testing.assert_allclose(t, [[np.pi, 4 * np.pi, np.pi, np.pi]])
    assert turn_seconds(start, np.array([np.nan]), to[:1], to_heading[:1], 1.0)[0, 0] == pytest.approx(np.pi / 2)
    assert turn_seconds(start, heading, to, to_heading, 1.0).shape == (1, 4)
