"""A bounded, ordered queue of encoded scans on disk, for while the center cannot be reached.

SQLite (WAL) in one file keeps the queue across a restart of the agent process; ``path=None`` keeps it
in memory (lockstep runs, tests). Entries are ordered by their sequence number. When a bound (bytes or
entries) is hit the oldest entries go first and are counted in ``dropped``: the newest view of the
scene is worth more than the oldest, and the robot never stops for a full buffer.
"""

from __future__ import annotations

import sqlite3
import threading
from pathlib import Path

_SCHEMA = """
CREATE TABLE IF NOT EXISTS scans (seq INTEGER PRIMARY KEY, payload BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value NOT NULL);
"""


class ScanBuffer:
    def __init__(self, path: Path | str | None = None, max_bytes: int = 512 * 1024 * 1024,
                 max_items: int = 100_000, run_tag: str | None = None) -> None:
        """``run_tag`` names the run the buffer belongs to (the mission clock's epoch): a buffer file left
        by another run of the same mission id is emptied instead of flushed into this one."""
        if max_bytes <= 0 or max_items <= 0:
            raise ValueError("ScanBuffer bounds must be positive")
        self.path = Path(path) if path is not None else None
        self.max_bytes = int(max_bytes)
        self.max_items = int(max_items)
        self.lock = threading.Lock()
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self.db = sqlite3.connect(str(self.path) if self.path else ":memory:", check_same_thread=False,
                                  isolation_level=None)  # autocommit: every push is on disk at once
        if self.path is not None:
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.executescript(_SCHEMA)
        self.stale_discarded = 0
        if run_tag is not None:
            row = self.db.execute("SELECT value FROM meta WHERE key = 'run'").fetchone()
            if row is not None and str(row[0]) != run_tag:
                self.stale_discarded = int(self.db.execute("SELECT COUNT(*) FROM scans").fetchone()[0])
                self.db.execute("DELETE FROM scans")
                self.db.execute("DELETE FROM meta")
            self.db.execute("INSERT OR REPLACE INTO meta (key, value) VALUES ('run', ?)", (run_tag,))
        row = self.db.execute("SELECT COUNT(*), COALESCE(SUM(LENGTH(payload)), 0) FROM scans").fetchone()
        self._items, self._bytes = int(row[0]), int(row[1])
        self.dropped = 0
        """Entries thrown away (oldest first) because a bound was hit."""
        self.pushed = 0

    # ------------------------------------------------------------------ queue
    def push(self, seq: int, payload: bytes) -> None:
        with self.lock:
            self.db.execute("BEGIN")
            cur = self.db.execute("INSERT OR IGNORE INTO scans (seq, payload) VALUES (?, ?)", (int(seq), payload))
            if cur.rowcount:
                self._items += 1
                self._bytes += len(payload)
                self.pushed += 1
            self.db.execute("INSERT OR REPLACE INTO meta (key, value) VALUES ('last_seq', MAX(?, COALESCE("
                            "(SELECT value FROM meta WHERE key = 'last_seq'), -1)))", (int(seq),))
            self._enforce_bounds()
            self.db.execute("COMMIT")

    def _enforce_bounds(self) -> None:
        while self._items > self.max_items or (self._bytes > self.max_bytes and self._items > 1):
            over = max(1, self._items - self.max_items)
            rows = self.db.execute("SELECT seq, LENGTH(payload) FROM scans ORDER BY seq LIMIT ?", (over,)).fetchall()
            if not rows:
                break
            self.db.execute("DELETE FROM scans WHERE seq <= ?", (rows[-1][0],))
            self._items -= len(rows)
            self._bytes -= sum(int(n) for _, n in rows)
            self.dropped += len(rows)

    def peek(self, n: int) -> list[tuple[int, bytes]]:
        """The ``n`` oldest entries, oldest first (they stay until ``remove``)."""
        with self.lock:
            rows = self.db.execute("SELECT seq, payload FROM scans ORDER BY seq LIMIT ?", (int(n),)).fetchall()
        return [(int(s), bytes(p)) for s, p in rows]

    def remove_upto(self, seq: int) -> int:
        """Forget every entry up to ``seq`` (sent, or acknowledged by the center); returns how many."""
        with self.lock:
            row = self.db.execute("SELECT COUNT(*), COALESCE(SUM(LENGTH(payload)), 0) FROM scans WHERE seq <= ?",
                                  (int(seq),)).fetchone()
            if row[0]:
                self.db.execute("DELETE FROM scans WHERE seq <= ?", (int(seq),))
                self._items -= int(row[0])
                self._bytes -= int(row[1])
            return int(row[0])

    @property
    def last_seq(self) -> int:
        """The highest sequence number ever pushed (kept across restarts): numbering goes on from it."""
        with self.lock:
            row = self.db.execute("SELECT value FROM meta WHERE key = 'last_seq'").fetchone()
        return -1 if row is None else int(row[0])

    def __len__(self) -> int:
        return self._items

    @property
    def bytes(self) -> int:
        return self._bytes

    def close(self) -> None:
        with self.lock:
            self.db.close()
