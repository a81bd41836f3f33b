"""The figures: mode/idle timelines read from events, and the PNGs they are drawn into."""

from __future__ import annotations

import pytest

from sim_agents.experiments import figures
from sim_agents.scenes import two_room_scene

EVENTS = [
    {"t": 0.0, "type": "mission_started"},
    {"t": 0.0, "type": "robot_joined", "robot": "r0"},
    {"t": 0.0, "type": "robot_joined", "robot": "r1"},
    {"t": 10.0, "type": "planning_round"},
    {"t": 30.0, "type": "mode_switched", "robot": "r1", "mode": "reconstructor", "previous": "explorer"},
    {"t": 40.0, "type": "robot_idle", "robot": "r0"},
    {"t": 45.0, "type": "planning_round"},
    {"t": 50.0, "type": "robot_busy", "robot": "r0"},
    {"t": 80.0, "type": "robot_idle", "robot": "r1"},
    {"t": 90.0, "type": "mission_finished"},
]


def test_timeline_from_events() -> None:
    tl = figures.timeline(EVENTS)
    assert (tl.start, tl.end, tl.planning) == (0.0, 90.0, [10.0, 45.0])
    assert tl.robots["r0"].modes == [(0.0, 90.0, "explorer")]
    assert tl.robots["r0"].idle == [(40.0, 50.0)]
    assert tl.robots["r1"].modes == [(0.0, 30.0, "explorer"), (30.0, 90.0, "reconstructor")]
    assert tl.robots["r1"].idle == [(80.0, 90.0)]  # idle until the mission ends
    assert tl.robots["r1"].switches == [30.0]


def test_first_mode_comes_from_the_first_switch() -> None:
    events = [{"t": 0.0, "type": "mission_started"},
              {"t": 5.0, "type": "mode_switched", "robot": "r2", "mode": "explorer", "previous": "reconstructor"},
              {"t": 9.0, "type": "mission_finished"}]
    assert figures.timeline(events).robots["r2"].modes[0] == (0.0, 5.0, "reconstructor")


def _png(path) -> bool:
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000


def test_gantt_chart_png(tmp_path) -> None:
    later = [{**e, "t": e["t"] * 1.5} for e in EVENTS]
    path = figures.gantt_chart([("Ours", EVENTS), ("NoFlow", later)], tmp_path / "gantt.png", title="test")
    assert _png(path)


@pytest.fixture(scope="module")
def scene():
    """The two-room scene: the floor plan under the path plot."""
    return two_room_scene(samples_per_object=100)


def test_path_plot_png(tmp_path, scene) -> None:
    detail = {
        "trails": {"r0": [(0, 0.8, 4.2), (5, 2.0, 4.0), (9, 5.0, 2.5)], "r1": [(0, 1.8, 4.2), (9, 1.0, 1.0)]},
        "tasks": [{"robot": "r0", "id": "t1", "kind": "TaskKind.EXPLORATION", "x": 5.0, "y": 2.5, "done": True},
                  {"robot": "r1", "id": "t2", "kind": "reconstruction", "x": 1.0, "y": 1.0, "done": False}],
        "events": [{"t": 9, "type": "task_failed", "task": "t2"}],
        "metrics": {"t_c_min": 0.2, "d_c_m": 9.0, "o_comp": 50.0},
    }
    path = figures.path_plot([("Ours", detail), ("NoFlow", detail)], scene, tmp_path / "paths.png", title="test")
    assert _png(path)


def test_fleet_plot_png(tmp_path) -> None:
    path = figures.fleet_plot({"ours": ([2, 4, 8], [20.0, 11.0, 7.0], [1.0, 0.5, 0.4]), "dong": ([], [], [])},
                              tmp_path / "fleet.png", "small")
    assert _png(path)


def test_timeshare_plot_png(tmp_path) -> None:
    row = {"scenes": "small", "method": "ours", "n": 2, "robot_s": 80.0, "exploration_s": 22.0,
           "exploration_driving_s": 4.0, "exploration_standing_s": 18.0, "reconstruction_s": 20.0,
           "reconstruction_driving_s": 4.0, "reconstruction_standing_s": 16.0,
           "turnaround_s": 0.0, "waiting_s": 8.0, "other_s": 30.0}
    assert _png(figures.timeshare_plot([row, {**row, "method": "dong"}], tmp_path / "share.png", robots=2))
    assert _png(figures.timeshare_plot([], tmp_path / "none.png", robots=4))  # a suite with no saved details


def test_a_margin_is_positive_when_ordered_as_claimed() -> None:
    assert figures.margin_percent(3.0, 4.0, "less") == pytest.approx(25.0)  # Ours 3 min against Dong's 4
    assert figures.margin_percent(5.0, 4.0, "less") == pytest.approx(-25.0)
    assert figures.margin_percent(80.0, 75.0, "greater") == pytest.approx(100 * 5 / 75)
    assert figures.margin_percent(1.0, 0.0, "less") == 0.0


def test_orderings_plot_png(tmp_path) -> None:
    claims = [("Ours below Dong in T-C", "yes", "less", {"small": [(0, 3.0, 4.0), (1, 2.5, 2.4)], "medium": []}),
              ("Ours below NBO×1 in D-C", "no", "less", {"small": [(0, 150.0, 20.0)]}),  # -650 %: at the edge
              ("NoEx above Ours in T-C", "yes", "greater", {"medium": [(0, 9.0, 3.0)]})]
    assert _png(figures.orderings_plot(claims, tmp_path / "orderings.png"))
    assert _png(figures.orderings_plot([], tmp_path / "none.png"))
