"""The monitor's event feed: numbered events and the mode timeline behind the Gantt chart."""

from __future__ import annotations

from center.core.events import EventLog
from center.monitor import LOST, MonitorFeed


def test_feed_numbers_events_and_hands_out_only_newer_ones() -> None:
    log = EventLog()
    feed = MonitorFeed(log, keep=3)
    for k in range(5):
        log.emit(float(k), "planning_round", generated=k)
    assert feed.seq == 5
    assert [e["seq"] for e in feed.since(0)] == [3, 4, 5]  # only the newest ``keep`` are kept
    assert [e["generated"] for e in feed.since(3)] == [3, 4]
    assert feed.since(5) == [] and feed.since(9) == []
    assert [e["seq"] for e in feed.since(0, limit=1)] == [5]


def test_timeline_follows_joins_switches_and_losses() -> None:
    log = EventLog()
    feed = MonitorFeed(log)
    log.emit(10.0, "robot_joined", robot="r0", x=0.0, y=0.0)
    log.emit(10.0, "mode_switched", robot="r0", mode="reconstructor", previous="explorer")  # at the join
    log.emit(12.0, "robot_joined", robot="r1", x=1.0, y=0.0)
    log.emit(20.0, "mode_switched", robot="r1", mode="reconstructor", previous="explorer")
    log.emit(30.0, "robot_lost", robot="r1", reason="no status")
    log.emit(35.0, "robot_back", robot="r1")
    log.emit(40.0, "mode_switched", robot="r0", mode="explorer", previous="reconstructor")
    assert feed.timelines() == {
        "r0": [(10.0, "reconstructor"), (40.0, "explorer")],
        "r1": [(12.0, "explorer"), (20.0, "reconstructor"), (30.0, LOST), (35.0, "reconstructor")],
    }
