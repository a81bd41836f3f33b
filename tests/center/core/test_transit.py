"""Far reconstruction viewpoints are reached arm tucked when the saved time beats the extra switches."""

from __future__ import annotations

import pytest

from center.core.transit import drive_seconds, route_length, transit_metres, with_transits
from protocol import Mode, Task, TaskKind

SPEEDS = dict(explorer_speed=0.6, reconstructor_speed=0.2, approach_m=1.5, switch_s=5.0)


def _recon(tid: str, route: list[tuple[float, float]], mode: Mode | None = None) -> Task:
    x, y = route[-1]
    viewpoint = (x + 0.3, y, 0.8, 0.0, -0.3)
    return Task(id=tid, kind=TaskKind.RECONSTRUCTION, x=x, y=y, theta=0.0, route=route, mode=mode,
                viewpoint=viewpoint, target=(x + 0.8, y, 0.5), views=[viewpoint])


def test_an_explorer_transits_whenever_the_route_outruns_the_approach() -> None:
    assert transit_metres(2.0, Mode.EXPLORER, **SPEEDS) == pytest.approx(0.5)
    assert transit_metres(1.4, Mode.EXPLORER, **SPEEDS) is None


def test_a_reconstructor_transits_only_when_two_switches_pay_off() -> None:
    # 10 s of switching; each metre driven fast saves 1/0.2 - 1/0.6 = 3.33 s
    assert transit_metres(1.5 + 2.9, Mode.RECONSTRUCTOR, **SPEEDS) is None
    assert transit_metres(1.5 + 3.1, Mode.RECONSTRUCTOR, **SPEEDS) == pytest.approx(3.1)


def test_transits_follow_the_mode_each_task_leaves_the_robot_in() -> None:
    near = _recon("a", [(0.0, 0.0), (2.0, 0.0)])  # from an explorer: 0.5 m fast
    close = _recon("b", [(2.0, 0.0), (5.0, 0.0)])  # from a reconstructor, 3 m: not worth two switches
    far = _recon("c", [(5.0, 0.0), (15.0, 0.0)])  # 10 m: worth it
    explore = Task(id="e", kind=TaskKind.EXPLORATION, x=0.0, y=0.0, theta=0.0)
    path = with_transits([explore, near, close, far], 1, Mode.EXPLORER, **SPEEDS)
    assert [t.transit_m for t in path] == [None, pytest.approx(0.5), None, pytest.approx(8.5)]
    assert path[0] is explore
    frozen = _recon("x", [(0.0, 0.0), (9.0, 0.0)], mode=Mode.EXPLORER)  # NoRe runs it as an explorer
    assert with_transits([frozen], 0, Mode.EXPLORER, **SPEEDS)[0].transit_m is None


def test_drive_seconds_counts_the_transit_at_explorer_speed() -> None:
    task = _recon("c", [(0.0, 0.0), (10.0, 0.0)]).model_copy(update={"transit_m": 8.5})
    assert route_length(task.route) == pytest.approx(10.0)
    assert drive_seconds(task, 0.6, 0.2) == pytest.approx(8.5 / 0.6 + 1.5 / 0.2)
    assert drive_seconds(task.model_copy(update={"transit_m": None}), 0.6, 0.2) == pytest.approx(50.0)
