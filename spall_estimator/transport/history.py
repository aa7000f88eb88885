# Copyright 2026 spall_estimator maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The estimate history of one bearing: an SQLite file that survives restarts.

One row per estimate update (stream stamp, width and its interval, A-to-D time,
passages, flags, speed, load, method, hardware_id, basis, the window's span). The file
is in WAL mode with ``synchronous=NORMAL``: a committed row survives the process being
killed (not a power cut). :class:`History` buffers rows and writes them when
:meth:`History.commit` is called (the node does once a second), so a ``kill -9`` loses
at most the last second.

A file that is not SQLite, is damaged, or is another program's database (its
``application_id`` is not this project's) is renamed aside, never deleted, to
``<name>.damaged-<UTC time>`` or ``<name>.foreign-<UTC time>``, and a new one is
started; :attr:`History.set_aside` says so in one line.

Size is bounded: beyond ``max_rows`` the older half of the rows is thinned, every
second row of it deleted, so the history keeps its whole time span while old points
grow sparser (each thinning halves the density of what is then the older half).
"""

from __future__ import annotations

from dataclasses import astuple, dataclass, fields
import datetime
import math
from pathlib import Path
import sqlite3
from typing import Iterable

from spall_estimator.errors import SpallEstimatorError

#: PRAGMA application_id of the project's history files ('SPAL')
APPLICATION_ID = 0x5350414C
SCHEMA_VERSION = 1


class HistoryError(SpallEstimatorError):
    """A history file cannot be created, read or written."""


@dataclass(frozen=True)
class HistoryRow:
    """
    One stored estimate.

    :param stamp_s: stream time of the estimate [s].
    :param width_m: windowed width [m].
    :param ci_low_m: low end of its 95% interval [m].
    :param ci_high_m: high end [m].
    :param tti_s: median A-to-D time [s].
    :param n_passes: passages in the window [1].
    :param flags: the estimate's flags, space-separated.
    :param shaft_hz: shaft speed [Hz].
    :param load_n: radial load [N].
    :param method: width method.
    :param hardware_id: the bearing.
    :param basis: ``passages`` or ``ensemble``.
    :param window_s: stream time the window spans [s].
    """

    stamp_s: float
    width_m: float
    ci_low_m: float
    ci_high_m: float
    tti_s: float
    n_passes: int
    flags: str
    shaft_hz: float
    load_n: float
    method: str
    hardware_id: str
    basis: str
    window_s: float


_COLUMNS = tuple(f.name for f in fields(HistoryRow))
_TYPES = {'stamp_s': 'REAL NOT NULL', 'n_passes': 'INTEGER', 'flags': 'TEXT', 'method': 'TEXT',
          'hardware_id': 'TEXT', 'basis': 'TEXT'}


def _utc() -> str:
    return datetime.datetime.now(datetime.timezone.utc).strftime('%Y%m%dT%H%M%SZ')


def _real(x: float) -> float | None:
    return float(x) if isinstance(x, (int, float)) and math.isfinite(x) else None


class History:
    """
    Open (or create) a history file.

    :param path: the SQLite file.
    :param max_rows: most rows kept before the older half is thinned [1].
    :raises HistoryError: if the file cannot be created (a missing folder, no permission).
    """

    def __init__(self, path: str | Path, max_rows: int = 200_000) -> None:
        if max_rows < 10:
            raise ValueError(f'max_rows must be at least 10, got {max_rows!r}')
        self.path = Path(path)
        self.max_rows = int(max_rows)
        #: one line saying which file was set aside and why, or None
        self.set_aside: str | None = None
        self._pending: list[HistoryRow] = []
        self.thinned = 0
        try:
            self._db = self._open()
        except sqlite3.DatabaseError as err:
            raise HistoryError(f'cannot use history file {self.path}: {err}') from err

    # ----------------------------------------------------------------- opening
    def _open(self) -> sqlite3.Connection:
        problem = self._check_existing() if self.path.exists() else None
        if problem is not None:
            kind, why = problem
            aside = self.path.with_name(f'{self.path.name}.{kind}-{_utc()}')
            for suffix in ('', '-wal', '-shm'):
                src = Path(str(self.path) + suffix)
                if src.exists():
                    src.rename(Path(str(aside) + suffix))
            self.set_aside = (f'history file {self.path} {why}: set aside as {aside.name}, '
                              'a new one started')
        if not self.path.parent.exists():
            raise HistoryError(f'cannot create history file {self.path}: the folder '
                               f'{self.path.parent} does not exist')
        try:
            db = sqlite3.connect(self.path, timeout=5.0)
        except sqlite3.OperationalError as err:
            raise HistoryError(f'cannot create history file {self.path}: {err}') from err
        db.execute('PRAGMA journal_mode=WAL')
        db.execute('PRAGMA synchronous=NORMAL')
        cols = ', '.join(f'{c} {_TYPES.get(c, "REAL")}' for c in _COLUMNS)
        with db:
            db.execute(f'PRAGMA application_id={APPLICATION_ID}')
            db.execute(f'PRAGMA user_version={SCHEMA_VERSION}')
            db.execute(f'CREATE TABLE IF NOT EXISTS estimates (id INTEGER PRIMARY KEY, {cols})')
            db.execute('CREATE INDEX IF NOT EXISTS estimates_stamp ON estimates (stamp_s)')
        return db

    def _check_existing(self) -> tuple[str, str] | None:
        """Say why an existing file cannot be used: (kind, reason), or None if it can."""
        try:
            with open(self.path, 'rb') as f:
                head = f.read(100)
        except OSError as err:
            raise HistoryError(f'cannot read history file {self.path}: {err.strerror}'
                               ) from err
        if not head:
            return None   # an empty file: SQLite makes a database of it
        if not head.startswith(b'SQLite format 3\0'):
            return 'foreign', 'is not an SQLite file'
        try:
            db = sqlite3.connect(f'file:{self.path}?mode=ro', uri=True, timeout=5.0)
            try:
                app = db.execute('PRAGMA application_id').fetchone()[0]
                if app != APPLICATION_ID:
                    return 'foreign', f"is another program's database (application_id {app})"
                ok = db.execute('PRAGMA quick_check').fetchone()[0]
                if ok != 'ok':
                    return 'damaged', f'is damaged ({ok})'
                have = [r[1] for r in db.execute('PRAGMA table_info(estimates)')]
                if have[1:] != list(_COLUMNS):
                    return 'foreign', 'has another layout'
            finally:
                db.close()
        except sqlite3.DatabaseError as err:
            return 'damaged', f'is damaged ({err})'
        return None

    # --------------------------------------------------------------- rows
    def add(self, row: HistoryRow) -> None:
        """
        Buffer one row; :meth:`commit` writes it.

        :param row: the estimate.
        """
        self._pending.append(row)

    def commit(self) -> int:
        """
        Write the buffered rows (one transaction), thinning old rows if needed.

        :returns: rows written [1].
        :raises HistoryError: if the file cannot be written (the rows stay buffered).
        """
        if not self._pending:
            return 0
        values = [tuple(_real(v) if isinstance(v, float) else v for v in astuple(r))
                  for r in self._pending]
        marks = ', '.join('?' for _ in _COLUMNS)
        try:
            with self._db:
                self._db.executemany(
                    f'INSERT INTO estimates ({", ".join(_COLUMNS)}) VALUES ({marks})', values)
            n = len(self._pending)
            self._pending.clear()
            while self.count() > self.max_rows:
                self._thin()
        except sqlite3.Error as err:
            raise HistoryError(f'cannot write history file {self.path}: {err}') from err
        return n

    def _thin(self) -> None:
        """Delete every second row of the older half (by stamp)."""
        n = self.count()
        with self._db:
            ids = [r[0] for r in self._db.execute(
                'SELECT id FROM estimates ORDER BY stamp_s, id LIMIT ?', (n // 2,))]
            drop = ids[1::2]
            self._db.executemany('DELETE FROM estimates WHERE id = ?', [(i,) for i in drop])
        self.thinned += len(drop)

    def count(self) -> int:
        """Give the number of stored rows [1]."""
        return int(self._db.execute('SELECT count(*) FROM estimates').fetchone()[0])

    def rows(self, since: float | None = None) -> list[HistoryRow]:
        """
        Read the stored rows in stamp order.

        :param since: only rows with ``stamp_s >= since`` [s], if given.
        :returns: the rows (NULLs read as NaN).
        """
        where, args = ('WHERE stamp_s >= ?', (since,)) if since is not None else ('', ())
        out = []
        for r in self._db.execute(f'SELECT {", ".join(_COLUMNS)} FROM estimates {where} '
                                  'ORDER BY stamp_s, id', args):
            out.append(HistoryRow(*[math.nan if v is None else v for v in r]))
        return out

    def last_stamp(self) -> float | None:
        """Give the latest stored stamp [s], or None for an empty history."""
        v = self._db.execute('SELECT max(stamp_s) FROM estimates').fetchone()[0]
        return None if v is None else float(v)

    def close(self) -> None:
        """Write what is buffered and close the file."""
        try:
            self.commit()
        finally:
            self._db.close()


def read_history(path: str | Path) -> list[HistoryRow]:
    """
    Read a history file without changing it.

    :param path: the SQLite file.
    :returns: its rows in stamp order.
    :raises HistoryError: for a missing, foreign or damaged file, in one line.
    """
    p = Path(path)
    if not p.is_file():
        raise HistoryError(f'no history file at {p}')
    try:
        db = sqlite3.connect(f'file:{p}?mode=ro', uri=True, timeout=5.0)
        try:
            if db.execute('PRAGMA application_id').fetchone()[0] != APPLICATION_ID:
                raise HistoryError(f'{p} is not a spall_estimator history file')
            rows = db.execute(f'SELECT {", ".join(_COLUMNS)} FROM estimates '
                              'ORDER BY stamp_s, id').fetchall()
        finally:
            db.close()
    except sqlite3.DatabaseError as err:
        raise HistoryError(f'{p} is not a readable history file: {err}') from err
    return [HistoryRow(*[math.nan if v is None else v for v in r]) for r in rows]


def rows_of(rows: Iterable[HistoryRow]) -> tuple[list[float], list[float], list[float]]:
    """
    Split rows into stamps, widths and window spans.

    :param rows: the rows.
    :returns: ``(stamps [s], widths [m], window spans [s])``.
    """
    rows = list(rows)
    return [r.stamp_s for r in rows], [r.width_m for r in rows], [r.window_s for r in rows]
