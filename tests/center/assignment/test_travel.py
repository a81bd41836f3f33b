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
