"""The SQLite trend database: one row per window per bearing, and the trackers' states.

Schema version 1 (``PRAGMA user_version = 1``; docs/prognostics.md section 8)::

    meta          (key TEXT PRIMARY KEY, value TEXT)         -- format, created_by
    bearings      (id INTEGER PRIMARY KEY, rig TEXT, bearing TEXT, UNIQUE (rig, bearing))
    windows       (bearing_id, t_s REAL, stamp_ns INTEGER, indicators TEXT (JSON),
                   health_index REAL, raw_index REAL, level TEXT, baseline_ready INTEGER,
                   onset_s REAL, moved TEXT, rul_s REAL, rul_low_s REAL, rul_high_s REAL,
                   rul_model TEXT, PRIMARY KEY (bearing_id, t_s)) WITHOUT ROWID
    tracker_state (bearing_id PRIMARY KEY, t_s REAL, state TEXT (JSON),
                   config TEXT (JSON), prior TEXT (JSON))

Why both rows and states: the state (a few kB of JSON, written in the same
transaction as the row it follows) restarts a tracker exactly and at once;
the rows hold every indicator, so a tracker whose configuration or prior
changed is rebuilt from them by replay, and ``bearing-monitor health`` plots
them. The database is opened in WAL mode (readers never block the writer,
a crash never leaves a half-written file) with ``synchronous = NORMAL`` (a
power cut may lose the last commits, never consistency). Every write is one
``BEGIN IMMEDIATE`` ... ``COMMIT`` transaction: it lands whole or not at all.

Every failure is a :class:`HistoryError` (an
:class:`~bearing_monitor.errors.InputError`) of one line naming the file:
locked by another writer, not an SQLite file, corrupt, or written by a newer
schema than this code knows.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sqlite3
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bearing_monitor.core.health.tracker import LEVELS, HealthState
from bearing_monitor.core.jsonable import json_float
from bearing_monitor.errors import InputError

__all__ = ['FORMAT', 'MEMORY', 'SCHEMA_VERSION', 'BearingSummary', 'HistoryError', 'HistoryRow',
           'StoredState', 'TrendHistory', 'config_json']

#: Version of the schema this module writes (``PRAGMA user_version``).
SCHEMA_VERSION = 1
#: ``meta.format`` of a trend database.
FORMAT = 'bearing_monitor.trend_history'
#: The path of a database that lives in memory only (nothing survives the process).
MEMORY = ':memory:'

_SCHEMA = (
    'CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)',
    'CREATE TABLE bearings (id INTEGER PRIMARY KEY, rig TEXT NOT NULL, bearing TEXT NOT NULL, '
    'UNIQUE (rig, bearing))',
    'CREATE TABLE windows (bearing_id INTEGER NOT NULL REFERENCES bearings(id), '
    't_s REAL NOT NULL, stamp_ns INTEGER NOT NULL, indicators TEXT NOT NULL, '
    'health_index REAL, raw_index REAL, '
    "level TEXT NOT NULL CHECK (level IN ('OK', 'WARN', 'ERROR')), "
    'baseline_ready INTEGER NOT NULL, onset_s REAL, moved TEXT, rul_s REAL, rul_low_s REAL, '
    "rul_high_s REAL, rul_model TEXT CHECK (rul_model IN ('life', 'degradation')), "
    'PRIMARY KEY (bearing_id, t_s)) WITHOUT ROWID',
    'CREATE TABLE tracker_state (bearing_id INTEGER PRIMARY KEY REFERENCES bearings(id), '
    't_s REAL NOT NULL, state TEXT NOT NULL, config TEXT NOT NULL, prior TEXT NOT NULL)',
)
_COLUMNS = ('t_s', 'stamp_ns', 'indicators', 'health_index', 'raw_index', 'level',
            'baseline_ready', 'onset_s', 'moved', 'rul_s', 'rul_low_s', 'rul_high_s',
            'rul_model')


class HistoryError(InputError):
    """The trend database cannot be used; one line naming the file and why."""


def _nan(v: Any) -> float:
    return math.nan if v is None else float(v)


@dataclass(frozen=True)
class HistoryRow:
    """One window of one bearing, as stored.

    Attributes
    ----------
    rig, bearing : str
        The key: rig (namespace or ``hardware_id``) and bearing name.
    t_s : float
        Time of the window on the stream's clock, s.
    stamp_ns : int
        The same time, ns (the window's stamp).
    indicators : mapping
        ``{'<channel>.<indicator>': value}`` (NaN allowed).
    health_index, raw_index : float
        Smoothed and raw index, ln of the ratio to baseline (NaN: none).
    level : str
        ``'OK'``, ``'WARN'`` or ``'ERROR'``.
    baseline_ready : bool
        The baseline was learned at this row.
    onset_s : float or None
        Time of the confirmed onset on the same clock, s.
    moved : str or None
        Indicator that moved at onset.
    rul_s, rul_low_s, rul_high_s : float or None
        RUL and 90 % interval, s.
    rul_model : str or None
        ``'degradation'`` (after onset), ``'life'`` (before), None while learning.
    """

    rig: str
    bearing: str
    t_s: float
    stamp_ns: int
    indicators: Mapping[str, float]
    health_index: float
    raw_index: float
    level: str
    baseline_ready: bool
    onset_s: float | None
    moved: str | None
    rul_s: float | None
    rul_low_s: float | None
    rul_high_s: float | None
    rul_model: str | None

    @classmethod
    def from_state(cls, rig: str, bearing: str, stamp_ns: int,
                   indicators: Mapping[str, float], state: HealthState) -> HistoryRow:
        """The row of a tracker state (RUL: the degradation model's, else the life-based)."""
        best = state.best_rul()
        model = None if best is None else ('degradation' if state.rul_s is not None
                                           else 'life')
        low, mid, high = (None, None, None) if best is None else (best[1], best[0], best[2])
        return cls(rig, bearing, state.t_s, int(stamp_ns), dict(indicators),
                   state.health_index, state.raw_index, state.level, state.baseline_ready,
                   state.onset_s, state.moved, mid, low, high, model)

    def values(self, bearing_id: int) -> tuple[Any, ...]:
        """The INSERT values (bearing id first, then :data:`_COLUMNS`)."""
        return (bearing_id, float(self.t_s), int(self.stamp_ns),
                json.dumps(dict(self.indicators), allow_nan=True, sort_keys=True),
                json_float(self.health_index), json_float(self.raw_index), self.level,
                int(bool(self.baseline_ready)), json_float(self.onset_s), self.moved,
                json_float(self.rul_s), json_float(self.rul_low_s), json_float(self.rul_high_s),
                self.rul_model)


@dataclass(frozen=True)
class StoredState:
    """A tracker's state after its last stored row, with what it was built with.

    Attributes
    ----------
    rig, bearing : str
        The key.
    t_s : float
        Time of the last row folded into the state, s.
    state : dict
        :meth:`~bearing_monitor.core.health.tracker.HealthTracker.state_dict`.
    config : dict
        The ``TrackerConfig`` fields (JSON).
    prior : dict
        :meth:`~bearing_monitor.core.health.prior.PrognosticsPrior.to_json_dict`.
    """

    rig: str
    bearing: str
    t_s: float
    state: Mapping[str, Any]
    config: Mapping[str, Any]
    prior: Mapping[str, Any]


@dataclass(frozen=True)
class BearingSummary:
    """What the database holds for one (rig, bearing)."""

    rig: str
    bearing: str
    rows: int
    first_t_s: float | None
    last_t_s: float | None


def config_json(config: Any) -> dict[str, Any]:
    """A config dataclass as JSON-ready fields (tuples as lists)."""
    return {k: list(v) if isinstance(v, tuple) else v
            for k, v in dataclasses.asdict(config).items()}


def _describe(path: str, exc: sqlite3.Error, timeout_s: float) -> str:
    text = ' '.join(str(exc).split()) or type(exc).__name__
    low = text.lower()
    if 'locked' in low or 'busy' in low:
        return (f'{path}: database is locked by another connection (waited {timeout_s:g} s); '
                'is another health node or tool writing it?')
    if 'not a database' in low:
        return f'{path}: not an SQLite database (or its header is corrupt)'
    if 'malformed' in low or 'corrupt' in low:
        return f'{path}: corrupt database ({text}); move it aside to start a new history'
    if 'unable to open' in low:
        return f'{path}: cannot open the database file ({text})'
    if 'readonly' in low or 'read-only' in low:
        return f'{path}: database is read-only ({text})'
    return f'{path}: {text}'


class TrendHistory:
    """An open trend database (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The database file (created with the schema when missing and ``create``).
    timeout_s : float
        How long a write waits for another connection's lock, s.
    create : bool
        Create a missing file and the schema (False: a missing file or one
        without the schema is a HistoryError; nothing is written).

    Raises
    ------
    HistoryError
        Locked, not an SQLite file, corrupt, a newer schema, a foreign
        database, or a missing file with ``create=False``.
    """

    def __init__(self, path: str | Path, *, timeout_s: float = 2.0, create: bool = True) -> None:
        self.path = str(path)
        self.timeout_s = float(timeout_s)
        self._may_create = create
        if not create and self.path != MEMORY and not Path(self.path).is_file():
            msg = f'{self.path}: no such trend database'
            raise HistoryError(msg)
        try:
            self._conn = sqlite3.connect(self.path, timeout=self.timeout_s,
                                         isolation_level=None)
        except sqlite3.Error as exc:
            raise HistoryError(_describe(self.path, exc, self.timeout_s)) from None
        try:
            with self._guard():
                self._open()
        except HistoryError:
            self._conn.close()
            raise

    @contextmanager
    def _guard(self) -> Iterator[None]:
        """Turn any sqlite3 error into one HistoryError line."""
        try:
            yield
        except sqlite3.Error as exc:
            raise HistoryError(_describe(self.path, exc, self.timeout_s)) from None

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        """``BEGIN IMMEDIATE`` .. ``COMMIT``; any error rolls the whole write back."""
        conn = self._conn
        with self._guard():
            conn.execute('BEGIN IMMEDIATE')
            try:
                yield conn
            except BaseException:
                conn.execute('ROLLBACK')
                raise
            conn.execute('COMMIT')

    def _open(self) -> None:
        conn = self._conn
        version = int(conn.execute('PRAGMA user_version').fetchone()[0])
        if version > SCHEMA_VERSION:
            msg = (f'{self.path}: trend database schema version {version} is newer than this '
                   f'bearing_monitor supports ({SCHEMA_VERSION}): upgrade bearing_monitor or '
                   'use another database')
            raise HistoryError(msg)
        if version == 0 and not self._may_create:
            msg = f'{self.path}: not a trend database (no schema version: empty or foreign)'
            raise HistoryError(msg)
        mode = conn.execute('PRAGMA journal_mode=WAL').fetchone()[0]
        # an in-memory database (no persistence: db_path '') has no WAL, and needs none
        if str(mode).lower() != ('memory' if self.path == MEMORY else 'wal'):
            msg = f'{self.path}: cannot switch the database to WAL mode (journal mode {mode})'
            raise HistoryError(msg)
        conn.execute('PRAGMA synchronous=NORMAL')
        conn.execute('PRAGMA foreign_keys=ON')
        if version == 0:
            self._create()
        try:
            fmt = conn.execute("SELECT value FROM meta WHERE key = 'format'").fetchone()
        except sqlite3.OperationalError:
            fmt = None  # no meta table: someone else's database
        if fmt is None or fmt[0] != FORMAT:
            msg = f'{self.path}: an SQLite database, but not a bearing_monitor trend history'
            raise HistoryError(msg)

    def _create(self) -> None:
        """Write the schema in one transaction (unless another process just did)."""
        with self._transaction() as conn:
            if int(conn.execute('PRAGMA user_version').fetchone()[0]) != 0:
                return
            if conn.execute("SELECT count(*) FROM sqlite_master WHERE type = 'table'"
                            ).fetchone()[0]:
                msg = (f'{self.path}: an SQLite database, but not a bearing_monitor trend '
                       'history (it has tables and no schema version)')
                raise HistoryError(msg)
            for statement in _SCHEMA:
                conn.execute(statement)
            conn.executemany('INSERT INTO meta VALUES (?, ?)',
                             [('format', FORMAT), ('created_by', 'bearing_monitor')])
            conn.execute(f'PRAGMA user_version = {SCHEMA_VERSION}')

    # -------------------------------------------------------------- lifecycle
    def close(self) -> None:
        """Close the connection (idempotent)."""
        self._conn.close()

    def __enter__(self) -> TrendHistory:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ reads
    def bearings(self) -> tuple[BearingSummary, ...]:
        """Every (rig, bearing) with its row count and time span, sorted."""
        with self._guard():
            got = self._conn.execute(
                'SELECT b.rig, b.bearing, count(w.t_s), min(w.t_s), max(w.t_s) FROM bearings b '
                'LEFT JOIN windows w ON w.bearing_id = b.id GROUP BY b.id '
                'ORDER BY b.rig, b.bearing').fetchall()
        return tuple(BearingSummary(r[0], r[1], int(r[2]), r[3], r[4]) for r in got)

    def rows(self, rig: str, bearing: str) -> tuple[HistoryRow, ...]:
        """Every stored row of one bearing, in time order."""
        with self._guard():
            got = self._conn.execute(
                f'SELECT {", ".join("w." + c for c in _COLUMNS)} FROM windows w '
                'JOIN bearings b ON b.id = w.bearing_id WHERE b.rig = ? AND b.bearing = ? '
                'ORDER BY w.t_s', (rig, bearing)).fetchall()
        return tuple(self._row(rig, bearing, r) for r in got)

    def _row(self, rig: str, bearing: str, r: Sequence[Any]) -> HistoryRow:
        try:
            indicators = {str(k): _nan(v) for k, v in json.loads(r[2]).items()}
            level = str(r[5])
            if level not in LEVELS:
                raise ValueError(level)
        except (TypeError, ValueError, AttributeError) as exc:
            msg = f'{self.path}: corrupt row of {rig}/{bearing} at t={r[0]!r} ({exc})'
            raise HistoryError(msg) from None
        return HistoryRow(rig, bearing, float(r[0]), int(r[1]), indicators, _nan(r[3]),
                          _nan(r[4]), level, bool(r[6]), r[7], r[8], r[9], r[10], r[11], r[12])

    def state(self, rig: str, bearing: str) -> StoredState | None:
        """The stored tracker state of one bearing (None: none stored)."""
        with self._guard():
            got = self._conn.execute(
                'SELECT s.t_s, s.state, s.config, s.prior FROM tracker_state s '
                'JOIN bearings b ON b.id = s.bearing_id WHERE b.rig = ? AND b.bearing = ?',
                (rig, bearing)).fetchone()
        if got is None:
            return None
        try:
            parts = [json.loads(v) for v in got[1:]]
        except ValueError as exc:
            msg = f'{self.path}: corrupt tracker state of {rig}/{bearing} ({exc})'
            raise HistoryError(msg) from None
        return StoredState(rig, bearing, float(got[0]), parts[0], parts[1], parts[2])

    # ----------------------------------------------------------------- writes
    def _bearing_id(self, conn: sqlite3.Connection, rig: str, bearing: str) -> int:
        conn.execute('INSERT OR IGNORE INTO bearings (rig, bearing) VALUES (?, ?)', (rig, bearing))
        return int(conn.execute('SELECT id FROM bearings WHERE rig = ? AND bearing = ?',
                                (rig, bearing)).fetchone()[0])

    def append(self, rows: Sequence[HistoryRow], states: Sequence[StoredState] = ()) -> None:
        """Store rows and states in one transaction: all of them, or (on error) none.

        Raises
        ------
        HistoryError
            Locked, corrupt, read-only, or a row at a time already stored for
            its bearing (the whole write is rolled back).
        """
        with self._transaction() as conn:
            for row in rows:
                bid = self._bearing_id(conn, row.rig, row.bearing)
                try:
                    conn.execute(f'INSERT INTO windows (bearing_id, {", ".join(_COLUMNS)}) '
                                 f'VALUES ({", ".join("?" * (len(_COLUMNS) + 1))})',
                                 row.values(bid))
                except sqlite3.IntegrityError:
                    msg = (f'{self.path}: {row.rig}/{row.bearing} already has a row at '
                           f't={row.t_s!r} s (nothing of this write was stored)')
                    raise HistoryError(msg) from None
            for st in states:
                bid = self._bearing_id(conn, st.rig, st.bearing)
                conn.execute('INSERT OR REPLACE INTO tracker_state VALUES (?, ?, ?, ?, ?)',
                             (bid, float(st.t_s), json.dumps(dict(st.state), allow_nan=True),
                              json.dumps(dict(st.config)), json.dumps(dict(st.prior))))
