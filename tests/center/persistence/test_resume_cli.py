"""``asyncscan center --resume``: refused with one line and exit 2 when there is nothing to resume."""

from __future__ import annotations

from asyncscan.cli import main
from center.persistence import MissionStore


def test_resume_of_an_unknown_mission_is_a_usage_error(tmp_path, capsys) -> None:
    assert main(["center", "--resume", "nope", "--data-dir", str(tmp_path), "--no-api"]) == 2
    err = capsys.readouterr().err.strip()
    assert "no stored mission 'nope'" in err and len(err.splitlines()) == 1


def test_a_finished_mission_is_not_resumed(tmp_path, capsys) -> None:
    store = MissionStore(tmp_path / "done")
    store.put_meta("settings", {"mission_id": "done"})
    store.put_meta("bookkeeping", {"state": "finished", "end_reason": "no task left to generate and all paths done"})
    store.close()
    assert main(["center", "--resume", "done", "--data-dir", str(tmp_path), "--no-api"]) == 2
    assert "mission already finished" in capsys.readouterr().err


def test_an_interrupted_mission_is_resumable(tmp_path) -> None:
    from center.persistence.resume import resumable_state

    store = MissionStore(tmp_path)
    store.put_meta("bookkeeping", {"state": "aborted", "end_reason": "center stopped"})
    assert resumable_state(store)["state"] == "running"
    store.close()
