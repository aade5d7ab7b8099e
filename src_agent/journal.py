"""The SRC's journal: accepted requests and their execution state, durable across crashes.

An SQLite database in WAL mode (stdlib `sqlite3`): an append-only table of records (JSON
objects) that `Courier.restore` and the NEW-EMAIL adaptor replay, and named counters (request
ids) that never go back. Each state transition is one transaction (`atomic()` groups the
records of a transition: "delivered" and the request's final record commit together or not at
all), committed with `synchronous=FULL` where an acknowledgement depends on it, so a
`src_agent` killed at any moment and restarted resumes without losing, duplicating or
re-delivering a request. SQLite's write-ahead log makes a write torn by a crash invisible:
the transaction it belonged to never happened.

Opening never fails on what the file holds: a file that is not a readable journal (damaged
pages, a journal of the older JSON-lines format, garbage) is moved aside to
`<name>.quarantine-<n>`; the records that could still be read are taken over, the lines or
rows that could not are written beside it, and `dropped` says how many records and bytes were
lost, for the log and the trace. The controller starts with what could be read.
"""

from __future__ import annotations

import json
import logging
import os
import sqlite3
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)
SQLITE_MAGIC = b"SQLite format 3\x00"
SALVAGE_WINDOW, SALVAGE_MISSES = 64, 16  # rows per read past a damaged page; empty windows before giving up
SCHEMA = (
    "CREATE TABLE IF NOT EXISTS records (seq INTEGER PRIMARY KEY, body TEXT NOT NULL)",
    "CREATE TABLE IF NOT EXISTS counters (name TEXT PRIMARY KEY, value INTEGER NOT NULL)",
)


@dataclass
class Dropped:
    """What opening the journal could not read: reported in the log and in the SRC's trace."""

    records: int = 0
    bytes: int = 0
    quarantine: str | None = None  # where the unreadable part was kept

    def __bool__(self) -> bool:
        return bool(self.records or self.bytes)

    def describe(self) -> str:
        return f"dropped {self.records} records / {self.bytes} bytes" + (
            f" (kept in {self.quarantine})" if self.quarantine else ""
        )


class Journal:
    """`durable=False` (the event trace): commits reach the OS, which keeps them when the process
    is killed, but are not fsynced — a record lost in a power cut costs nothing to redo."""

    def __init__(self, path: Path, durable: bool = True) -> None:
        self.path, self.durable = path, durable
        self.dropped = Dropped()
        self._counters_left: list[tuple[str, int]] = []  # counters of a damaged journal, taken over
        self._lock = threading.RLock()
        self._depth = 0
        path.parent.mkdir(parents=True, exist_ok=True)
        salvaged = self._check(path)
        self._db = self._connect(path)
        if salvaged is not None:
            self._take_over(salvaged)
        if self.dropped:
            log.error("journal %s was damaged: %s", path.name, self.dropped.describe())

    # ------------------------------------------------------------------ opening
    def _connect(self, path: Path) -> sqlite3.Connection:
        fresh = not path.exists()
        db = sqlite3.connect(path, isolation_level=None, check_same_thread=False)
        if fresh:
            os.chmod(path, 0o600)
        db.execute("PRAGMA journal_mode=WAL")
        db.execute(f"PRAGMA synchronous={'FULL' if self.durable else 'NORMAL'}")
        for statement in SCHEMA:
            db.execute(statement)
        return db

    def _check(self, path: Path) -> list[tuple[int, str]] | None:
        """None if `path` is a sound journal (or none at all); else the records that could be read
        from it (it is moved aside first)."""
        if not path.exists() or path.stat().st_size == 0:
            return None
        with open(path, "rb") as fh:
            head = fh.read(100)
        if head[: len(SQLITE_MAGIC)] != SQLITE_MAGIC:
            return self._salvage_lines(path)
        try:
            db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
            try:
                ok = db.execute("PRAGMA quick_check").fetchone()[0] == "ok"
                rows = self._read_rows(db) if ok else None
            finally:
                db.close()
        except sqlite3.DatabaseError:
            ok, rows = False, None
        if ok and rows is not None and all(body is not None for _seq, body in rows):
            self.dropped.bytes += _torn_log_bytes(path, int.from_bytes(head[16:18], "big"))
            return None
        return self._salvage_rows(path, rows)

    @staticmethod
    def _read_rows(db: sqlite3.Connection) -> list[tuple[int, str | None]]:
        return _read_rows(db)

    def _quarantine_path(self) -> Path:
        n = 1
        while (candidate := self.path.with_name(f"{self.path.name}.quarantine-{n}")).exists():
            n += 1
        return candidate

    def _move_aside(self, path: Path) -> Path:
        target = self._quarantine_path()
        os.replace(path, target)
        for suffix in ("-wal", "-shm"):
            side = path.with_name(path.name + suffix)
            if side.exists():
                os.replace(side, target.with_name(target.name + suffix))
        self.dropped.quarantine = target.name
        return target

    def _salvage_lines(self, path: Path) -> list[tuple[int, str]]:
        """A journal of the older JSON-lines format, or garbage: keep every line that is a record."""
        data = path.read_bytes()
        good: list[tuple[int, str]] = []
        for line in data.splitlines():
            text = _text(line)
            if text is None:
                if line.strip():
                    self.dropped.records += 1
                    self.dropped.bytes += len(line) + 1
                continue
            good.append((len(good) + 1, text))
        self._move_aside(path)
        return good

    def _salvage_rows(self, path: Path, rows: list[tuple[int, str | None]] | None) -> list[tuple[int, str]]:
        size = path.stat().st_size + sum(
            p.stat().st_size for p in (path.with_name(path.name + s) for s in ("-wal", "-shm")) if p.exists()
        )
        target = self._move_aside(path)
        self._counters_left = _read_counters(target)
        if rows is None:  # not even the table could be read as it is: read what a damaged file still gives
            rows, self._counters_left = _salvage_damaged(target)
        good = [(seq, body) for seq, body in rows if body is not None]
        self.dropped.records += sum(1 for seq, body in rows if body is None and seq >= 0)
        if rows and rows[-1][0] < 0:  # pages were lost: count what did not come back as dropped bytes
            self.dropped.bytes += max(0, size - sum(len(body) for _seq, body in good))
        return good

    def _take_over(self, rows: list[tuple[int, str]]) -> None:
        with self.atomic():
            self._db.executemany("INSERT INTO records (seq, body) VALUES (?, ?)", rows)
            for name, value in self._counters_left:
                self.raise_counter(name, value)

    # ------------------------------------------------------------------ writing
    @contextmanager
    def atomic(self) -> Iterator[None]:
        """Group the records of one state transition: they commit together at the end of the
        outermost block (also when the block raises: what was done in memory is on record)."""
        with self._lock:
            if self._depth == 0:
                self._db.execute("BEGIN IMMEDIATE")
            self._depth += 1
            try:
                yield
            finally:
                self._depth -= 1
                if self._depth == 0:
                    self._db.execute("COMMIT")

    def append(self, record: dict[str, Any]) -> None:
        body = json.dumps(record, separators=(",", ":"))
        with self.atomic():
            self._db.execute("INSERT INTO records (body) VALUES (?)", (body,))

    def next_value(self, counter: str) -> int:
        """The next value of a named counter (1, 2, ...): durable before it is returned, so a value
        handed out is never handed out again, whatever becomes of what it named."""
        with self.atomic():
            self._db.execute(
                "INSERT INTO counters (name, value) VALUES (?, 1) "
                "ON CONFLICT(name) DO UPDATE SET value = value + 1",
                (counter,),
            )
            return int(
                self._db.execute("SELECT value FROM counters WHERE name = ?", (counter,)).fetchone()[0]
            )

    def raise_counter(self, counter: str, at_least: int) -> None:
        """Make sure the counter has reached `at_least` (ids taken from records older than it)."""
        with self.atomic():
            self._db.execute(
                "INSERT INTO counters (name, value) VALUES (?, ?) "
                "ON CONFLICT(name) DO UPDATE SET value = MAX(value, excluded.value)",
                (counter, at_least),
            )

    # ------------------------------------------------------------------ reading
    def replay(self) -> list[dict[str, Any]]:
        """Every record, in the order it was written."""
        with self._lock:
            rows = self._db.execute("SELECT body FROM records ORDER BY seq").fetchall()
        return [json.loads(body) for (body,) in rows]

    def __len__(self) -> int:
        with self._lock:
            return int(self._db.execute("SELECT COUNT(*) FROM records").fetchone()[0])

    def close(self) -> None:
        with self._lock:
            self._db.close()


class MemoryJournal(list[dict[str, Any]]):
    """A journal kept in memory (projection, tests): the same interface, nothing durable.

    It is the list of its records, so a test can hand it to `restore` as a controller
    restarted from it would get it."""

    def __init__(self) -> None:
        super().__init__()
        self.counters: dict[str, int] = {}

    @contextmanager
    def atomic(self) -> Iterator[None]:
        yield

    def next_value(self, counter: str) -> int:
        self.counters[counter] = self.counters.get(counter, 0) + 1
        return self.counters[counter]

    def raise_counter(self, counter: str, at_least: int) -> None:
        self.counters[counter] = max(self.counters.get(counter, 0), at_least)

    def replay(self) -> list[dict[str, Any]]:
        return list(self)


def _text(raw: bytes | str | None) -> str | None:
    """The record text of a stored body: UTF-8 JSON of an object, or None."""
    if raw is None:
        return None
    try:
        text = raw.decode("utf-8") if isinstance(raw, bytes) else raw
        return text if isinstance(json.loads(text), dict) else None
    except (UnicodeDecodeError, ValueError):
        return None


def _read_rows(db: sqlite3.Connection, after: int = 0, limit: int = -1) -> list[tuple[int, str | None]]:
    """Rows from `after` on, as text (a body that is not UTF-8 JSON object text reads as None);
    a damaged page ends the list with (-1, None)."""
    out: list[tuple[int, str | None]] = []
    try:
        query = "SELECT seq, CAST(body AS BLOB) FROM records WHERE seq > ? ORDER BY seq LIMIT ?"
        for seq, raw in db.execute(query, (after, limit)):
            out.append((int(seq), _text(raw)))
    except sqlite3.DatabaseError:
        out.append((-1, None))
    return out


def _salvage_damaged(path: Path) -> tuple[list[tuple[int, str | None]], list[tuple[str, int]]]:
    """The rows (and counters) a damaged database file still holds: a truncated file is padded to
    the size its header declares (SQLite refuses it as it is), then read in order; past a
    damaged page, on in windows, until a run of windows gives nothing."""
    copy = path.with_name(path.name + ".salvage")
    try:
        data = path.read_bytes()
        pages, page_size = int.from_bytes(data[28:32], "big"), int.from_bytes(data[16:18], "big") or 65536
        copy.write_bytes(data + b"\0" * max(0, pages * page_size - len(data)))
        db = sqlite3.connect(f"file:{copy}?mode=ro", uri=True)
    except (OSError, sqlite3.DatabaseError):
        return [(-1, None)], []
    try:
        rows = _read_rows(db)
        damaged = bool(rows) and rows[-1][0] < 0
        last, misses = max([s for s, _b in rows] + [0]), 0
        while damaged and misses < SALVAGE_MISSES:
            window = _read_rows(db, last + SALVAGE_WINDOW * misses, SALVAGE_WINDOW)
            found = [(s, b) for s, b in window if s >= 0]
            rows[-1:-1] = found
            misses = 0 if found else misses + 1
            last = max([last] + [s for s, _b in found])
        return (rows if damaged or not rows else [*rows, (-1, None)]), _read_counters(copy)
    except sqlite3.DatabaseError:
        return [(-1, None)], []
    finally:
        db.close()
        copy.unlink(missing_ok=True)


def _read_counters(path: Path) -> list[tuple[str, int]]:
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            return [(str(n), int(v)) for n, v in db.execute("SELECT name, value FROM counters")]
        finally:
            db.close()
    except (sqlite3.DatabaseError, ValueError, TypeError):
        return []


def _torn_log_bytes(path: Path, page_size: int) -> int:
    """Bytes at the end of the write-ahead log that are no whole frame: a write torn by a crash
    (SQLite ignores them, and with them the transaction they belonged to)."""
    wal = path.with_name(path.name + "-wal")
    size = wal.stat().st_size if wal.exists() else 0
    frame = 24 + (page_size if page_size != 1 else 65536)
    return (size - 32) % frame if size > 32 and page_size else 0
