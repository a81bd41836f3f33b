"""The per-robot scan sequence filter: duplicates and re-sends are recognised, gaps counted, memory bounded."""

from __future__ import annotations

from center.core.robots import SeqWindow


def test_duplicates_and_out_of_order_arrivals() -> None:
    w = SeqWindow()
    assert [w.add(s) for s in (5, 6, 8, 6, 7, 8, 9)] == [True, True, True, False, True, False, True]
    assert (w.contiguous, w.highest, w.count, w.missing) == (9, 9, 5, 0)


def test_gaps_are_counted_and_filled_by_resends() -> None:
    w = SeqWindow()
    for s in (1, 2, 5, 6):
        w.add(s)
    assert w.missing == 2 and w.contiguous == 2
    assert w.add(3) and w.add(4) and not w.add(4)
    assert w.missing == 0 and w.contiguous == 6


def test_a_gap_that_never_fills_is_given_up() -> None:
    w = SeqWindow(max_above=8)
    w.add(1)
    for s in range(3, 20):
        w.add(s)
    assert w.skipped == 1 and w.missing == 1 and len(w.above) == 0 and w.contiguous == 19


def test_a_number_far_ahead_is_not_plausible() -> None:
    w = SeqWindow()
    assert w.plausible(10**12)  # the first scan sets where numbering starts
    w.add(3)
    assert w.plausible(4) and w.plausible(3 + w.max_jump) and not w.plausible(4 + w.max_jump)
