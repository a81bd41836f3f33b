"""The agent's scan buffer: ordered, bounded (oldest dropped and counted), on disk across restarts."""

from __future__ import annotations

from agent.buffer import ScanBuffer


def test_fifo_by_sequence_number() -> None:
    buf = ScanBuffer()
    for seq in (3, 1, 2):
        buf.push(seq, bytes([seq]) * 4)
    assert [s for s, _ in buf.peek(10)] == [1, 2, 3] and len(buf) == 3 and buf.bytes == 12
    assert buf.remove_upto(2) == 2
    assert buf.peek(10) == [(3, b"\x03" * 4)] and buf.last_seq == 3


def test_bounds_drop_the_oldest_and_count_them() -> None:
    buf = ScanBuffer(max_bytes=100, max_items=5)
    for seq in range(1, 9):
        buf.push(seq, b"x" * 10)
    assert [s for s, _ in buf.peek(10)] == [4, 5, 6, 7, 8] and buf.dropped == 3
    for seq in range(9, 12):
        buf.push(seq, b"y" * 40)
    assert buf.bytes <= 100 and buf.peek(1)[0][0] >= 9 and buf.dropped > 3


def test_survives_a_restart_of_the_agent_but_not_another_run(tmp_path) -> None:
    path = tmp_path / "m-r0.sqlite"
    buf = ScanBuffer(path, run_tag="epoch-1")
    buf.push(7, b"seven")
    buf.push(8, b"eight")
    buf.close()
    again = ScanBuffer(path, run_tag="epoch-1")
    assert again.peek(5) == [(7, b"seven"), (8, b"eight")] and again.last_seq == 8
    again.close()
    other = ScanBuffer(path, run_tag="epoch-2")  # a new run of the same mission id: nothing of the old one
    assert len(other) == 0 and other.stale_discarded == 2 and other.last_seq == -1
    other.close()
