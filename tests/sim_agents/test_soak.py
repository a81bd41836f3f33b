"""The soak's figures: an agent without an exit summary leaves the dropped count a lower bound."""

from __future__ import annotations

from sim_agents.soak import SoakResult


def _result(**details) -> SoakResult:
    return SoakResult("distributed", 16, 600.0, 600.0, 1000, 1.6, 0, 10, 900.0, 950.0, 990.0, "running", details)


def test_agents_without_a_link_summary_are_counted_and_printed() -> None:
    assert _result(agents_reporting=16).unaccounted_agents == 0
    partial = _result(agents_reporting=15)
    assert partial.unaccounted_agents == 1
    assert "1 agent(s) printed no link summary" in partial.lines()[1]
    assert _result().unaccounted_agents == 0  # the lockstep soak has no agent processes
    assert "link summary" not in _result(agents_reporting=16).lines()[1]
