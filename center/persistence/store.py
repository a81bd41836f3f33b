"""The mission store on disk: SQLite (WAL) for the metadata, append-only segment files for scan payloads.

Layout under ``directory`` (the mission's output folder):

    mission.sqlite     meta (params, settings, bookkeeping), scans index, task paths by revision,
                       task targets, robot records, robot trails, events
    scans/seg-NNNNNN.bin   scan payloads exactly as they came off the wire (the msgpack codec's bytes,
                       arrays zlib-compressed), one after the other

A payload is appended and flushed to its segment before its index row is committed, so a process that
dies at any point leaves at worst unindexed bytes at a segment's end, which are ignored (and written
past). With ``durable`` the segment is fsynced and SQLite runs ``synchronous=FULL``, which survives a
power cut too; the default survives a crash of the process (SIGKILL), the failure this store is for.

One ``MissionStore`` belongs to one process; it is safe to call from several threads (one lock). Other
processes may open the same file read-only meanwhile (``MissionStore.open_readonly``).
"""

from __future__ import annotations

import io
import json
import os
import sqlite3
import threading
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

DB_NAME = "mission.sqlite"
SEGMENT_BYTES = 256 * 1024 * 1024
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS scans (
    id INTEGER PRIMARY KEY AUTOINCREMENT, robot TEXT NOT NULL, seq INTEGER NOT NULL, sim_time REAL NOT NULL,
    kind TEXT NOT NULL, segment INTEGER NOT NULL, offset INTEGER NOT NULL, length INTEGER NOT NULL,
    crc INTEGER NOT NULL, UNIQUE (robot, seq));
CREATE TABLE IF NOT EXISTS paths (
    robot TEXT NOT NULL, revision INTEGER NOT NULL, sim_time REAL NOT NULL, payload BLOB NOT NULL,
    PRIMARY KEY (robot, revision));
CREATE TABLE IF NOT EXISTS task_targets (task TEXT PRIMARY KEY, robot TEXT NOT NULL, targets BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS robots (robot TEXT PRIMARY KEY, record TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS trails (robot TEXT NOT NULL, t REAL NOT NULL, x REAL NOT NULL, y REAL NOT NULL);
CREATE INDEX IF NOT EXISTS trails_by_robot ON trails (robot, t);
CREATE TABLE IF NOT EXISTS events (id INTEGER PRIMARY KEY AUTOINCREMENT, t REAL NOT NULL, type TEXT NOT NULL,
    data TEXT NOT NULL);
"""


class StoreError(RuntimeError):
    """The store is missing, unreadable or damaged."""


@dataclass(frozen=True)
class StoredScan:
    robot: str
    seq: int
    sim_time: float
    kind: str
    payload: bytes


def _npy(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.asarray(array, dtype=np.float64), allow_pickle=False)
    return zlib.compress(buf.getvalue(), 1)


def _from_npy(blob: bytes) -> np.ndarray:
    return np.load(io.BytesIO(zlib.decompress(blob)), allow_pickle=False)


class MissionStore:
    def __init__(self, directory: Path | str, durable: bool = False, readonly: bool = False) -> None:
        self.directory = Path(directory)
        self.durable = durable
        self.readonly = readonly
        self.lock = threading.RLock()
        db = self.directory / DB_NAME
        if readonly:
            if not db.is_file():
                raise StoreError(f"no mission store at {db}")
            self.db = sqlite3.connect(f"file:{db}?mode=ro", uri=True, check_same_thread=False, timeout=10.0)
            tables = {name for (name,) in self.db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            if "scans" not in tables:  # the writer created the file and has not written the schema yet
                self.db.close()
                raise StoreError(f"the mission store at {db} is not initialised yet")
        else:
            (self.directory / "scans").mkdir(parents=True, exist_ok=True)
            self.db = sqlite3.connect(db, check_same_thread=False, timeout=10.0, isolation_level="DEFERRED")
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute(f"PRAGMA synchronous={'FULL' if durable else 'NORMAL'}")
            self.db.executescript(_SCHEMA)
            self.db.commit()
        self._segment_no = 0
        self._segment: Any = None
        self._segment_size = 0
        self._readers: dict[int, Any] = {}

    @classmethod
    def open_readonly(cls, directory: Path | str) -> MissionStore:
        return cls(directory, readonly=True)

    @staticmethod
    def exists(directory: Path | str) -> bool:
        return (Path(directory) / DB_NAME).is_file()

    # ------------------------------------------------------------------ meta
    def put_meta(self, key: str, value: Any) -> None:
        with self.lock:
            self.db.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (key, json.dumps(value)))

    def get_meta(self, key: str, default: Any = None) -> Any:
        with self.lock:
            row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return default if row is None else json.loads(row[0])

    # ------------------------------------------------------------------ scans
    def _segment_path(self, number: int) -> Path:
        return self.directory / "scans" / f"seg-{number:06d}.bin"

    def _open_segment(self) -> None:
        if self._segment is not None and self._segment_size < SEGMENT_BYTES:
            return
        if self._segment is not None:
            self._segment.close()
            self._segment_no += 1
        elif self._segment_no == 0:
            row = self.db.execute("SELECT MAX(segment) FROM scans").fetchone()
            self._segment_no = int(row[0]) if row and row[0] is not None else 1
        self._segment = open(self._segment_path(self._segment_no), "ab")  # noqa: SIM115 - kept open
        self._segment_size = self._segment.tell()  # bytes past the last indexed scan are written past
        if self._segment_size >= SEGMENT_BYTES:
            self._segment.close()
            self._segment = None
            self._segment_no += 1
            self._open_segment()

    def add_scan(self, robot: str, seq: int, sim_time: float, kind: str, payload: bytes) -> bool:
        """Append one accepted scan; False (nothing written) when (robot, seq) is stored already."""
        with self.lock:
            if self.db.execute("SELECT 1 FROM scans WHERE robot = ? AND seq = ?", (robot, seq)).fetchone():
                return False
            self._open_segment()
            offset = self._segment_size
            self._segment.write(payload)
            self._segment_size += len(payload)
            self.db.execute(
                "INSERT INTO scans (robot, seq, sim_time, kind, segment, offset, length, crc)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (robot, int(seq), float(sim_time), kind, self._segment_no, offset, len(payload),
                 zlib.crc32(payload)))
            return True

    def scan_count(self) -> int:
        with self.lock:
            return int(self.db.execute("SELECT COUNT(*) FROM scans").fetchone()[0])

    def highest_seqs(self) -> dict[str, int]:
        with self.lock:
            return {r: int(s) for r, s in self.db.execute("SELECT robot, MAX(seq) FROM scans GROUP BY robot")}

    def iter_scans(self) -> Iterator[StoredScan]:
        """Every stored scan in the order the center accepted it; a damaged payload raises ``StoreError``."""
        with self.lock:
            rows = self.db.execute(
                "SELECT robot, seq, sim_time, kind, segment, offset, length, crc FROM scans ORDER BY id").fetchall()
        for robot, seq, t, kind, segment, offset, length, crc in rows:
            fh = self._readers.get(segment)
            if fh is None:
                fh = self._readers[segment] = open(self._segment_path(segment), "rb")  # noqa: SIM115
            fh.seek(offset)
            payload = fh.read(length)
            if len(payload) != length or zlib.crc32(payload) != crc:
                raise StoreError(f"scan {robot}/{seq} is damaged in segment {segment} at {offset}")
            yield StoredScan(robot, int(seq), float(t), kind, payload)

    # ------------------------------------------------------------------ paths and tasks
    def add_path(self, robot: str, revision: int, sim_time: float, payload: bytes) -> None:
        with self.lock:
            self.db.execute("INSERT OR REPLACE INTO paths (robot, revision, sim_time, payload) VALUES (?, ?, ?, ?)",
                            (robot, int(revision), float(sim_time), payload))

    def latest_paths(self) -> dict[str, bytes]:
        """The newest revision of every robot's task path (encoded ``TaskPath``)."""
        with self.lock:
            rows = self.db.execute(
                "SELECT p.robot, p.payload FROM paths p JOIN (SELECT robot, MAX(revision) AS rev FROM paths"
                " GROUP BY robot) m ON p.robot = m.robot AND p.revision = m.rev").fetchall()
        return {r: bytes(b) for r, b in rows}

    def path_payloads_newest_first(self, robot: str, below: int) -> Iterator[bytes]:
        """Encoded task paths of ``robot`` older than revision ``below``, newest first (read in pages)."""
        page = 64
        while True:
            with self.lock:
                rows = self.db.execute("SELECT revision, payload FROM paths WHERE robot = ? AND revision < ? "
                                       "ORDER BY revision DESC LIMIT ?", (robot, int(below), page)).fetchall()
            for revision, payload in rows:
                below = int(revision)
                yield bytes(payload)
            if len(rows) < page:
                return

    def path_revisions(self, robot: str) -> list[int]:
        with self.lock:
            return [int(r) for (r,) in self.db.execute(
                "SELECT revision FROM paths WHERE robot = ? ORDER BY revision", (robot,))]

    def add_task_targets(self, task_id: str, robot: str, targets: np.ndarray) -> None:
        with self.lock:
            self.db.execute("INSERT OR IGNORE INTO task_targets (task, robot, targets) VALUES (?, ?, ?)",
                            (task_id, robot, _npy(targets)))

    def task_targets(self) -> dict[str, np.ndarray]:
        with self.lock:
            rows = self.db.execute("SELECT task, targets FROM task_targets").fetchall()
        return {t: _from_npy(bytes(b)) for t, b in rows}

    # ------------------------------------------------------------------ robots
    def put_robot(self, robot: str, record: dict[str, Any]) -> None:
        with self.lock:
            self.db.execute("INSERT OR REPLACE INTO robots (robot, record) VALUES (?, ?)", (robot, json.dumps(record)))

    def robots(self) -> dict[str, dict[str, Any]]:
        with self.lock:
            return {r: json.loads(rec) for r, rec in self.db.execute("SELECT robot, record FROM robots")}

    def add_trail(self, robot: str, points: list[tuple[float, float, float]]) -> None:
        with self.lock:
            self.db.executemany("INSERT INTO trails (robot, t, x, y) VALUES (?, ?, ?, ?)",
                                [(robot, float(t), float(x), float(y)) for t, x, y in points])

    def trails(self) -> dict[str, list[tuple[float, float, float]]]:
        out: dict[str, list[tuple[float, float, float]]] = {}
        with self.lock:
            for robot, t, x, y in self.db.execute("SELECT robot, t, x, y FROM trails ORDER BY robot, rowid"):
                out.setdefault(robot, []).append((float(t), float(x), float(y)))
        return out

    # ------------------------------------------------------------------ events
    def add_events(self, events: list[dict[str, Any]]) -> None:
        if not events:
            return
        with self.lock:
            self.db.executemany("INSERT INTO events (t, type, data) VALUES (?, ?, ?)",
                                [(float(e.get("t", 0.0)), str(e.get("type")), json.dumps(e, default=str))
                                 for e in events])

    def event_count(self, kind: str | None = None) -> int:
        with self.lock:
            if kind is None:
                return int(self.db.execute("SELECT COUNT(*) FROM events").fetchone()[0])
            return int(self.db.execute("SELECT COUNT(*) FROM events WHERE type = ?", (kind,)).fetchone()[0])

    # ------------------------------------------------------------------ transactions
    def commit(self) -> None:
        """Make everything added so far durable: segment bytes first, then the index that points at them."""
        with self.lock:
            if self.readonly:
                return
            if self._segment is not None:
                self._segment.flush()
                if self.durable:
                    os.fsync(self._segment.fileno())
            self.db.commit()

    def close(self) -> None:
        with self.lock:
            if not self.readonly:
                self.commit()
            if self._segment is not None:
                self._segment.close()
                self._segment = None
            for fh in self._readers.values():
                fh.close()
            self._readers.clear()
            self.db.close()
