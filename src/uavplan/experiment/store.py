"""The campaign store: one SQLite file, settings in `meta`, one committed row per finished run.

WAL mode and one transaction per run, UNIQUE(algorithm, seed): a run that is stored survives a
crash or a power cut, and an interrupted campaign resumes where it stopped.
"""

from __future__ import annotations

import json
import os
import sqlite3
import stat
import warnings
from pathlib import Path
from typing import Any

from ..errors import UserError
from ..files import ensure_dir
from .records import STORE_COLUMNS, RunRecord, create_table_sql

STORE_NAME = "campaign.sqlite"
#: Settings that must match between a store and the command that resumes it.
CHECKED_SETTINGS = ("scenario_hash", "algorithms", "seed", "population", "iterations",
                    "waypoints", "version", "zone_margin")


class CodeChangedWarning(UserWarning):
    """A store is resumed with other package sources than the ones that began it."""


class Store:
    """SQLite store of a campaign: settings in `meta`, one row per finished run in `runs`.

    Every SQLite or JSON failure (a corrupted file, a replaced table, a full disk) becomes one
    UserError naming the store and SQLite's own reason.
    """

    def __init__(self, path: str | Path) -> None:
        """Open (or create) the store file and its tables; refuse a zero-length file (what a
        crash or a truncation leaves), which SQLite would silently take as a new store."""
        self.path = Path(path)
        try:
            info = self.path.stat()
        except FileNotFoundError:
            info = None
        except OSError as exc:
            raise UserError(f"{self.path}: cannot open the campaign store:"
                            f" {exc.strerror or exc}") from None
        if info is not None and not stat.S_ISREG(info.st_mode):
            raise UserError(f"{self.path}: not a campaign store (not a regular file)")
        if info is not None and info.st_size == 0 and not _has_wal(self.path):
            raise UserError(f"{self.path}: empty file, not a campaign store; {FORCE_HINT}")
        self.db: sqlite3.Connection | None = None
        try:
            self.db = sqlite3.connect(self.path, isolation_level=None)
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=FULL")  # a committed run survives power loss
            self.db.executescript("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY,"
                                  " value TEXT NOT NULL);" + create_table_sql())
            columns = [row[1] for row in self.db.execute("PRAGMA table_info(runs)")]
        except sqlite3.Error as exc:
            self.close()
            raise self._error(exc, "open") from None
        if columns != list(STORE_COLUMNS):
            self.close()
            raise UserError(f"{self.path}: not a campaign store of this uavplan: its runs"
                            f" table has the columns {', '.join(columns)}; {FORCE_HINT}")

    def _error(self, exc: Exception, doing: str) -> UserError:
        """One line for a failed store operation, with SQLite's (or the OS's) reason."""
        reason = str(exc)
        if "unable to open database file" in reason:
            reason = _open_problem(self.path) or reason
        if "malformed" in reason or "not a database" in reason:
            return UserError(f"{self.path}: not a campaign store, or a corrupted one ({reason});"
                             f" {FORCE_HINT}")
        return UserError(f"{self.path}: cannot {doing} the campaign store: {reason}")

    def close(self) -> None:
        """Close the connection."""
        if self.db is not None:
            self.db.close()
            self.db = None

    def settings(self) -> dict[str, Any] | None:
        """The stored settings, or None for a new store."""
        try:
            row = self.db.execute("SELECT value FROM meta WHERE key = 'settings'").fetchone()
        except sqlite3.Error as exc:
            raise self._error(exc, "read") from None
        if row is None:
            return None
        try:
            settings = json.loads(row[0])
        except (TypeError, ValueError, RecursionError) as exc:
            raise UserError(f"{self.path}: the stored settings are not valid JSON ({exc});"
                            f" {FORCE_HINT}") from None
        if not isinstance(settings, dict):
            raise UserError(f"{self.path}: the stored settings are not a JSON object;"
                            f" {FORCE_HINT}")
        return settings

    def set_settings(self, settings: dict[str, Any]) -> None:
        """Record the settings (one transaction)."""
        self._write("INSERT OR REPLACE INTO meta VALUES ('settings', ?)",
                    (json.dumps(settings, sort_keys=True),))

    def done(self) -> set[tuple[str, int]]:
        """The (algorithm, seed) pairs already stored."""
        try:
            return {(str(a), int(s)) for a, s in
                    self.db.execute("SELECT algorithm, seed FROM runs")}
        except (sqlite3.Error, TypeError, ValueError) as exc:
            raise self._error(exc, "read") from None

    def add(self, record: RunRecord) -> bool:
        """Commit one finished run (one transaction); False if it was already stored."""
        return self._write(f"INSERT OR IGNORE INTO runs ({', '.join(STORE_COLUMNS)})"
                           f" VALUES ({', '.join('?' * len(STORE_COLUMNS))})", record.row()) == 1

    def _write(self, sql: str, values: tuple[Any, ...]) -> int:
        """One statement in its own transaction; the rows it changed. On failure the
        transaction is rolled back when SQLite has not done so itself (a full disk does), and
        SQLite's reason is what the UserError says."""
        try:
            self.db.execute("BEGIN IMMEDIATE")
            cur = self.db.execute(sql, values)
            self.db.execute("COMMIT")
        except sqlite3.Error as exc:
            if self.db.in_transaction:
                try:
                    self.db.execute("ROLLBACK")
                except sqlite3.Error:
                    pass  # the reason to report is the first failure
            raise self._error(exc, "write to") from None
        except BaseException:
            if self.db.in_transaction:
                self.db.execute("ROLLBACK")
            raise
        return cur.rowcount

    def records(self) -> list[RunRecord]:
        """Every stored run, ordered by algorithm and seed."""
        try:
            cur = self.db.execute(f"SELECT {', '.join(STORE_COLUMNS)} FROM runs"
                                  " ORDER BY algorithm, seed")
            rows = cur.fetchall()
        except sqlite3.Error as exc:
            raise self._error(exc, "read") from None
        out = []
        for row in rows:
            try:
                out.append(RunRecord.from_row(dict(zip(STORE_COLUMNS, row, strict=True))))
            except (TypeError, ValueError, KeyError, RecursionError) as exc:
                raise UserError(f"{self.path}: a stored run ({row[0]!s:.40}, seed"
                                f" {row[1]!s:.30}) is corrupted: {exc}; {FORCE_HINT}") from None
        return out


#: How to get past a store that cannot be used.
FORCE_HINT = (f"`uavplan compare` with another --out, or with --force, starts over (the old"
              f" store is kept as {STORE_NAME}.old)")


def _has_wal(path: Path) -> bool:
    """True when a write-ahead log with content sits beside the store file."""
    wal = path.with_name(path.name + "-wal")
    return wal.exists() and wal.stat().st_size > 0


def _open_problem(path: Path) -> str | None:
    """Why the store file cannot be opened for writing, in the OS's words (SQLite only says
    "unable to open database file")."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        return f"{exc.strerror or exc} ({exc.filename or path})"
    os.close(fd)
    return None


def _set_aside(out_dir: Path) -> None:
    """Move the store and its WAL files to campaign.sqlite.old*."""
    for suffix in ("", "-wal", "-shm"):
        src = out_dir / (STORE_NAME + suffix)
        if src.exists():
            try:
                src.replace(out_dir / (STORE_NAME + ".old" + suffix))
            except OSError as exc:
                raise UserError(f"{src}: cannot set the old store aside:"
                                f" {exc.strerror or exc}") from None


def open_store(out_dir: Path, settings: dict[str, Any], force: bool) -> Store:
    """Open or create DIR/campaign.sqlite for these settings, refusing (unless force) one made
    with other settings or one that cannot be read; with force the old store is kept as
    campaign.sqlite.old."""
    ensure_dir(out_dir)
    path = out_dir / STORE_NAME
    store = None
    try:
        store = Store(path)
        stored = store.settings()
        store.records()  # a corrupted run is found now, not after the missing runs are done
    except UserError:
        if store is not None:
            store.close()
        if not force or not path.exists():
            raise
        _set_aside(out_dir)
        store, stored = Store(path), None
    if stored is not None:
        diff = [k for k in CHECKED_SETTINGS if stored.get(k) != settings[k]]
        if not diff and stored.get("code_hash") != settings["code_hash"]:
            warnings.warn(f"{path}: the uavplan sources changed since this store was begun"
                          f" (code {_show(stored.get('code_hash'))} -> "
                          f"{_show(settings['code_hash'])}); runs already stored were made by"
                          f" the earlier code", CodeChangedWarning, stacklevel=2)
        if diff and not force:
            store.close()
            parts = [f"{k} {_show(stored.get(k))} (now {_show(settings[k])})" for k in diff]
            raise UserError(f"{path}: the store was made with other settings: {'; '.join(parts)};"
                            f" use another --out, or --force to start over (the old store is"
                            f" kept as {STORE_NAME}.old)")
        if diff:
            store.close()
            _set_aside(out_dir)
            store = Store(path)
    store.set_settings(settings)
    return store


def _show(value: Any) -> str:
    """A setting as a message shows it: hashes shortened, lists joined."""
    if isinstance(value, str) and len(value) == 64:
        return value[:12]
    if isinstance(value, list):
        return ",".join(map(str, value))
    return str(value)
