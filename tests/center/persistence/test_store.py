"""The mission store: scans indexed in SQLite with their bytes in append-only segments, paths by revision."""

from __future__ import annotations

import numpy as np
import pytest

from center.persistence import MissionStore, StoreError


def test_scans_round_trip_in_order_and_duplicates_are_refused(tmp_path) -> None:
    store = MissionStore(tmp_path)
    for seq in (1, 2, 3):
        assert store.add_scan("r0", seq, seq * 0.5, "lidar", bytes([seq]) * (10 * seq))
    assert store.add_scan("r1", 1, 0.7, "depth-head", b"other")
    assert not store.add_scan("r0", 2, 1.0, "lidar", b"again")  # (robot, seq) is stored once
    store.commit()
    store.close()
    again = MissionStore(tmp_path)
    scans = list(again.iter_scans())
    assert [(s.robot, s.seq) for s in scans] == [("r0", 1), ("r0", 2), ("r0", 3), ("r1", 1)]
    assert scans[2].payload == b"\x03" * 30 and scans[3].kind == "depth-head"
    assert again.scan_count() == 4 and again.highest_seqs() == {"r0": 3, "r1": 1}
    again.close()


def test_uncommitted_scans_and_torn_segment_tails_are_ignored(tmp_path) -> None:
    """A center killed between writing a payload and committing its index row loses only that scan."""
    store = MissionStore(tmp_path)
    store.add_scan("r0", 1, 0.0, "lidar", b"kept")
    store.commit()
    store.add_scan("r0", 2, 0.1, "lidar", b"torn")  # bytes written, index row never committed
    store._segment.flush()
    store.db.rollback()
    store.db.close()  # the process dies here
    after = MissionStore(tmp_path)
    assert [s.payload for s in after.iter_scans()] == [b"kept"]
    assert after.add_scan("r0", 2, 0.1, "lidar", b"resent")  # written past the torn tail
    after.commit()
    assert [s.payload for s in after.iter_scans()] == [b"kept", b"resent"]
    after.close()


def test_a_damaged_payload_is_reported(tmp_path) -> None:
    store = MissionStore(tmp_path)
    store.add_scan("r0", 1, 0.0, "lidar", b"abcdef")
    store.commit()
    segment = next((tmp_path / "scans").iterdir())
    segment.write_bytes(b"abcxyz")
    with pytest.raises(StoreError, match="damaged"):
        list(store.iter_scans())
    store.close()


def test_paths_robots_targets_events_and_meta(tmp_path) -> None:
    store = MissionStore(tmp_path)
    store.add_path("r0", 0, 0.0, b"rev0")
    store.add_path("r0", 2, 5.0, b"rev2")
    store.add_path("r1", 1, 3.0, b"r1rev1")
    store.add_task_targets("t3", "r0", np.array([[1.0, 2.0], [3.0, 4.5]]))
    store.put_robot("r0", {"id": "r0", "x": 1.5})
    store.add_trail("r0", [(0.0, 1.0, 1.0), (1.0, 1.5, 1.0)])
    store.add_events([{"t": 1.0, "type": "robot_joined", "robot": "r0"}])
    store.put_meta("bookkeeping", {"state": "running", "task_seq": 3})
    store.commit()
    reader = MissionStore.open_readonly(tmp_path)  # another process may look while the center writes
    assert reader.latest_paths() == {"r0": b"rev2", "r1": b"r1rev1"}
    assert reader.path_revisions("r0") == [0, 2]
    np.testing.assert_array_equal(reader.task_targets()["t3"], [[1.0, 2.0], [3.0, 4.5]])
    assert reader.robots() == {"r0": {"id": "r0", "x": 1.5}}
    assert reader.trails()["r0"][-1] == (1.0, 1.5, 1.0)
    assert reader.event_count("robot_joined") == 1
    assert reader.get_meta("bookkeeping")["task_seq"] == 3 and reader.get_meta("missing", 7) == 7
    reader.close()
    store.close()


def test_a_reader_racing_the_writer_gets_a_clear_error_not_a_missing_table(tmp_path) -> None:
    """The center creates the file before its schema: a reader that opens it in between is told so."""
    import sqlite3

    from center.persistence.store import DB_NAME

    sqlite3.connect(tmp_path / DB_NAME).close()  # the file, no tables yet
    assert MissionStore.exists(tmp_path)
    with pytest.raises(StoreError, match="not initialised"):
        MissionStore.open_readonly(tmp_path)
    MissionStore(tmp_path).close()
    MissionStore.open_readonly(tmp_path).close()
