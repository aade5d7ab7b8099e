"""MINERVA's learned model of the time it takes to move between exhibits (book §6.2.2).

"Learning takes place whenever the robot has successfully moved from one exhibit to another, in
which case the time for the completion of the navigation task is stored and the estimate is
updated using the maximum likelihood estimator." The time to move depends on the visitors around
the robot far more than on the distance, so the tour composer plans with these estimates, not
with path lengths.

The table is an SQLite file (`default_path()`: `travel-times.sqlite` in `RHINO_DATA_DIR`, the
project's `./data` by default) with two tables: every raw example (from, to, seconds, the sim
time it was recorded at), and per directed pair the running maximum-likelihood estimate of a
Gaussian: n, mean and M2 (Welford's update, one transaction with the example, so the two never
disagree). The MLE variance is M2 / n (numpy's `var(ddof=0)`), not the unbiased M2 / (n - 1).

A pair without examples falls back to the reverse direction (walking b -> a takes about as long
as a -> b), and without those to a prior: the straight-line distance between the two poses over
a nominal speed, with a wide standard deviation, flagged `prior=True`.

Two processes may open the same file (the SRC records, `rhino tours stats` reads): WAL mode,
SQLite's own locking, a busy timeout and short transactions (`BEGIN IMMEDIATE` for the
read-modify-write of an estimate). A file that is not such a table (not SQLite, damaged pages,
another schema) is moved aside to `<name>.corrupt-<n>` and a fresh table is started, with a
warning naming the path: what the robot learned is worth less than a robot that keeps working.
"""

from __future__ import annotations

import logging
import math
import os
import sqlite3
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, TypeVar

from maps.satd import SatdMap

log = logging.getLogger(__name__)

FILE_NAME = "travel-times.sqlite"
SCHEMA_VERSION = "rhino-travel-times/1"
NOMINAL_SPEED = 0.35  # m/s: MINERVA's progress among visitors, for the prior only
PRIOR_CV = 1.0  # the prior's std as a fraction of its mean: it knows the distance, not the crowd
PRIOR_MIN_STD = 10.0  # s: even a short hop may be blocked by a visitor for a while
BUSY_TIMEOUT = 10.0  # s: how long to wait for the other process's transaction
_TABLES = {
    "meta": ["key", "value"],
    "examples": ["id", "src", "dst", "seconds", "recorded_at"],
    "estimates": ["src", "dst", "n", "mean", "m2"],
}
_CREATE = (
    "CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)",
    "CREATE TABLE IF NOT EXISTS examples (id INTEGER PRIMARY KEY, src TEXT NOT NULL, dst TEXT NOT NULL,"
    " seconds REAL NOT NULL, recorded_at REAL)",
    "CREATE TABLE IF NOT EXISTS estimates (src TEXT NOT NULL, dst TEXT NOT NULL, n INTEGER NOT NULL,"
    " mean REAL NOT NULL, m2 REAL NOT NULL, PRIMARY KEY (src, dst))",
)
_CORRUPT = {"SQLITE_NOTADB", "SQLITE_CORRUPT"}
T = TypeVar("T")


def default_path() -> Path:
    """Where the table lives: `RHINO_DATA_DIR`/travel-times.sqlite, else the project's ./data (as
    `tcx.config.data_dir`, read here without importing zenoh)."""
    root = os.environ.get("RHINO_DATA_DIR") or Path(__file__).resolve().parents[2] / "data"
    return Path(root).resolve() / FILE_NAME


@dataclass(frozen=True)
class Estimate:
    """A travel-time estimate (s): the MLE of a Gaussian over `n` examples, or a prior (n == 0)."""

    mean: float
    std: float
    n: int
    prior: bool = False
    reverse: bool = False  # estimated from the examples of the opposite direction


@dataclass(frozen=True)
class PairStats:
    """One row of the statistics table: a directed pair and its estimate."""

    src: str
    dst: str
    n: int
    mean: float
    std: float


class TravelModel(Protocol):
    """What the tour composer needs: an estimate for any two names it plans with."""

    def estimate(self, a: str, b: str) -> Estimate: ...


class NotLearning:
    """A travel model's estimates, with trips that are not recorded: the prior alone when the
    table cannot be opened (the guide), the table as a projection reads it."""

    def __init__(self, times: TravelModel) -> None:
        self.times = times

    def estimate(self, a: str, b: str) -> Estimate:
        return self.times.estimate(a, b)

    def record(self, a: str, b: str, seconds: float, at: float | None = None) -> Estimate:
        return self.times.estimate(a, b)


class CorruptTable(Exception):
    """The file is an SQLite database, but not a travel-time table of this schema."""


def welford(n: int, mean: float, m2: float, x: float) -> tuple[int, float, float]:
    """One step of Welford's running mean and sum of squared deviations (numerically stable, and
    incremental: the estimate is updated in place, the examples are never re-read)."""
    n += 1
    delta = x - mean
    mean += delta / n
    return n, mean, m2 + delta * (x - mean)


def positions_of(satd: SatdMap) -> dict[str, tuple[float, float]]:
    """The names a tour moves between and where: each exhibit's presentation pose, each place."""
    out = {name: (e.presentation[0], e.presentation[1]) for name, e in satd.exhibits.items()}
    out |= {name: (p.pose[0], p.pose[1]) for name, p in satd.places.items()}
    return out


class PriorTimes:
    """The prior alone: straight-line distance over a nominal speed, std PRIOR_CV of the mean."""

    def __init__(self, positions: Mapping[str, tuple[float, float]], nominal_speed: float = NOMINAL_SPEED):
        if not (math.isfinite(nominal_speed) and nominal_speed > 0):
            raise ValueError(f"nominal speed must be a positive number of m/s, got {nominal_speed!r}")
        self.positions = dict(positions)
        self.nominal_speed = nominal_speed

    def check(self, name: str) -> None:
        if name not in self.positions:
            raise ValueError(f"unknown exhibit or place {name!r}")

    def estimate(self, a: str, b: str) -> Estimate:
        self.check(a)
        self.check(b)
        (ax, ay), (bx, by) = self.positions[a], self.positions[b]
        mean = math.hypot(bx - ax, by - ay) / self.nominal_speed
        std = 0.0 if a == b else max(PRIOR_CV * mean, PRIOR_MIN_STD)
        return Estimate(mean, std, 0, prior=True)


class TravelTimes:
    """The learned travel-time table (see the module docstring).

    `positions` (name -> (x, y); `TravelTimes.for_map` takes them from a map) are the names that
    may be recorded and the poses of the prior; without them any name is accepted and a pair
    without examples has no estimate (`rhino tours stats` only reads the table).
    """

    def __init__(
        self,
        path: Path | str | None = None,
        positions: Mapping[str, tuple[float, float]] | None = None,
        *,
        nominal_speed: float = NOMINAL_SPEED,
    ) -> None:
        self.path = Path(path) if path is not None else default_path()
        self._prior = PriorTimes(positions, nominal_speed) if positions is not None else None
        self.rebuilt: list[Path] = []  # where corrupt files were moved to, oldest first
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db: sqlite3.Connection | None = None
        try:
            self._db = self._connect()
        except (sqlite3.DatabaseError, CorruptTable) as exc:
            if not _is_corrupt(exc):
                raise
            self._rebuild(exc)

    @classmethod
    def for_map(
        cls, satd: SatdMap, path: Path | str | None = None, *, nominal_speed: float = NOMINAL_SPEED
    ) -> TravelTimes:
        """The table for a museum map: its exhibits and places are the names it knows."""
        return cls(path, positions_of(satd), nominal_speed=nominal_speed)

    # ------------------------------------------------------------------ opening
    def _connect(self) -> sqlite3.Connection:
        # One connection, used by one thread at a time: the SRC opens the table while it sets up
        # and its interpreter thread records and reads; sqlite's per-thread check would refuse that.
        db = sqlite3.connect(self.path, timeout=BUSY_TIMEOUT, isolation_level=None, check_same_thread=False)
        try:
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("PRAGMA synchronous=NORMAL")  # an example lost in a power cut costs one trip
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            if not tables:
                self._transaction(db, _create)
            else:
                _check_schema(db, tables)
        except BaseException:
            db.close()
            raise
        return db

    def _rebuild(self, exc: BaseException) -> None:
        """Move the unusable file (and its WAL) aside and start a fresh table."""
        if self._db is not None:
            self._db.close()
            self._db = None
        n = 1
        while (aside := self.path.with_name(f"{self.path.name}.corrupt-{n}")).exists():
            n += 1
        os.replace(self.path, aside)
        for suffix in ("-wal", "-shm"):
            side = self.path.with_name(self.path.name + suffix)
            if side.exists():
                os.replace(side, aside.with_name(aside.name + suffix))
        self.rebuilt.append(aside)
        message = (
            f"travel-time table {self.path} is unusable ({exc}); moved aside to {aside.name}, "
            "starting a fresh table"
        )
        log.warning("%s", message)
        warnings.warn(message, RuntimeWarning, stacklevel=3)
        self._db = self._connect()

    def _run(self, op: Callable[[sqlite3.Connection], T]) -> T:
        """Run `op` on the connection; a table found corrupt meanwhile is rebuilt and `op` retried once."""
        try:
            return op(self._conn())
        except (sqlite3.DatabaseError, CorruptTable) as exc:
            if not _is_corrupt(exc):
                raise
            self._rebuild(exc)
            return op(self._conn())

    def _conn(self) -> sqlite3.Connection:
        if self._db is None:
            raise ValueError(f"travel-time table {self.path} is closed")
        return self._db

    @staticmethod
    def _transaction(db: sqlite3.Connection, op: Callable[[sqlite3.Connection], T]) -> T:
        db.execute("BEGIN IMMEDIATE")  # the write lock first: no other process updates in between
        try:
            result = op(db)
        except BaseException:
            try:
                db.execute("ROLLBACK")
            except sqlite3.Error:
                pass
            raise
        db.execute("COMMIT")
        return result

    def close(self) -> None:
        if self._db is not None:
            self._db.close()
            self._db = None

    def __enter__(self) -> TravelTimes:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ learning
    def _check_name(self, name: object) -> str:
        if not isinstance(name, str) or not name:
            raise ValueError(f"an exhibit or place name must be a non-empty string, got {name!r}")
        if self._prior is not None:
            self._prior.check(name)
        return name

    def record(self, a: str, b: str, seconds: float, at: float | None = None) -> Estimate:
        """Store one completed navigation a -> b that took `seconds` (recorded at sim time `at`) and
        update the pair's estimate; the new estimate is returned. Bad input stores nothing."""
        self._check_name(a)
        self._check_name(b)
        if a == b:
            raise ValueError(f"travel time {a} -> {b}: a trip needs two different places")
        if isinstance(seconds, bool) or not isinstance(seconds, (int, float)):
            raise ValueError(f"travel time {a} -> {b}: {seconds!r} is not a number of seconds")
        if not math.isfinite(seconds) or seconds < 0:
            raise ValueError(f"travel time {a} -> {b}: {seconds!r} is not a finite non-negative time")
        if at is not None and not (isinstance(at, (int, float)) and math.isfinite(at)):
            raise ValueError(f"travel time {a} -> {b}: recorded_at {at!r} is not a finite sim time")
        x = float(seconds)

        def update(db: sqlite3.Connection) -> tuple[int, float, float]:
            db.execute(
                "INSERT INTO examples (src, dst, seconds, recorded_at) VALUES (?, ?, ?, ?)",
                (a, b, x, None if at is None else float(at)),
            )
            row = db.execute("SELECT n, mean, m2 FROM estimates WHERE src = ? AND dst = ?", (a, b)).fetchone()
            n0, mean0, m20 = row if row is not None else (0, 0.0, 0.0)
            n, mean, m2 = welford(int(n0), float(mean0), float(m20), x)
            db.execute(
                "INSERT INTO estimates (src, dst, n, mean, m2) VALUES (?, ?, ?, ?, ?) ON CONFLICT (src, dst)"
                " DO UPDATE SET n = excluded.n, mean = excluded.mean, m2 = excluded.m2",
                (a, b, n, mean, m2),
            )
            return n, mean, m2

        n, mean, m2 = self._run(lambda db: self._transaction(db, update))
        return Estimate(mean, math.sqrt(m2 / n), n)

    def _row(self, a: str, b: str) -> tuple[int, float, float] | None:
        row = self._run(
            lambda db: db.execute(
                "SELECT n, mean, m2 FROM estimates WHERE src = ? AND dst = ?", (a, b)
            ).fetchone()
        )
        return (int(row[0]), float(row[1]), float(row[2])) if row and row[0] > 0 else None

    def estimate(self, a: str, b: str) -> Estimate:
        """The estimate for a -> b: its own examples, else those of b -> a, else the prior."""
        self._check_name(a)
        self._check_name(b)
        if a == b:
            return Estimate(0.0, 0.0, 0, prior=True)
        for src, dst, reverse in ((a, b, False), (b, a, True)):
            row = self._row(src, dst)
            if row is not None:
                n, mean, m2 = row
                return Estimate(mean, math.sqrt(m2 / n), n, reverse=reverse)
        if self._prior is None:
            raise ValueError(f"no examples for {a} -> {b}, and no positions for a prior")
        return self._prior.estimate(a, b)

    # ------------------------------------------------------------------ statistics
    def examples(self) -> int:
        """How many raw examples the table holds (the book's MLE used 1,016)."""
        return int(self._run(lambda db: db.execute("SELECT COUNT(*) FROM examples").fetchone()[0]))

    def pairs(self) -> list[PairStats]:
        """Every directed pair with examples, sorted by (from, to)."""
        rows = self._run(
            lambda db: db.execute("SELECT src, dst, n, mean, m2 FROM estimates ORDER BY src, dst").fetchall()
        )
        return [
            PairStats(s, d, int(n), float(mean), math.sqrt(m2 / n)) for s, d, n, mean, m2 in rows if n > 0
        ]


def _create(db: sqlite3.Connection) -> None:
    for statement in _CREATE:
        db.execute(statement)
    db.execute("INSERT OR IGNORE INTO meta (key, value) VALUES ('schema', ?)", (SCHEMA_VERSION,))


def _check_schema(db: sqlite3.Connection, tables: set[str]) -> None:
    for table, columns in _TABLES.items():
        if table not in tables:
            raise CorruptTable(f"no table {table!r}")
        found = [r[1] for r in db.execute(f"PRAGMA table_info({table})")]
        if found != columns:
            raise CorruptTable(f"table {table!r} has columns {found}, expected {columns}")
    row = db.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()
    if row is None or row[0] != SCHEMA_VERSION:
        raise CorruptTable(f"schema {row[0] if row else None!r}, expected {SCHEMA_VERSION!r}")


def _is_corrupt(exc: BaseException) -> bool:
    """A file that is not (or no longer) a travel-time table; a busy or read-only one is not."""
    if isinstance(exc, CorruptTable):
        return True
    if isinstance(exc, sqlite3.DatabaseError):
        name = getattr(exc, "sqlite_errorname", "")
        text = str(exc).lower()
        return name in _CORRUPT or "not a database" in text or "malformed" in text
    return False
