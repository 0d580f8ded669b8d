"""The campaign store: one SQLite file, settings in `meta`, one committed row per finished run.

WAL mode and one transaction per run, UNIQUE(algorithm, seed): a run that is stored survives a
crash or a power cut, and an interrupted campaign resumes where it stopped.
"""

from __future__ import annotations

import json
import sqlite3
import warnings
from pathlib import Path
from typing import Any

from ..errors import UserError
from .records import STORE_COLUMNS, RunRecord, create_table_sql

STORE_NAME = "campaign.sqlite"
#: Settings that must match between a store and the command that resumes it.
CHECKED_SETTINGS = ("scenario_hash", "algorithms", "seed", "population", "iterations",
                    "waypoints", "version")


class CodeChangedWarning(UserWarning):
    """A store is resumed with other package sources than the ones that began it."""


class Store:
    """SQLite store of a campaign: settings in `meta`, one row per finished run in `runs`."""

    def __init__(self, path: str | Path) -> None:
        """Open (or create) the store file and its tables."""
        self.path = Path(path)
        try:
            self.db = sqlite3.connect(self.path, isolation_level=None)
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=FULL")  # a committed run survives power loss
            self.db.executescript("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY,"
                                  " value TEXT NOT NULL);" + create_table_sql())
        except sqlite3.DatabaseError as exc:
            raise UserError(f"{self.path}: not a campaign store: {exc}") from None

    def close(self) -> None:
        """Close the connection."""
        self.db.close()

    def settings(self) -> dict[str, Any] | None:
        """The stored settings, or None for a new store."""
        row = self.db.execute("SELECT value FROM meta WHERE key = 'settings'").fetchone()
        return None if row is None else json.loads(row[0])

    def set_settings(self, settings: dict[str, Any]) -> None:
        """Record the settings (one transaction)."""
        with self.db:
            self.db.execute("INSERT OR REPLACE INTO meta VALUES ('settings', ?)",
                            (json.dumps(settings, sort_keys=True),))

    def done(self) -> set[tuple[str, int]]:
        """The (algorithm, seed) pairs already stored."""
        return {(a, int(s)) for a, s in self.db.execute("SELECT algorithm, seed FROM runs")}

    def add(self, record: RunRecord) -> bool:
        """Commit one finished run (one transaction); False if it was already stored."""
        self.db.execute("BEGIN IMMEDIATE")
        try:
            cur = self.db.execute(f"INSERT OR IGNORE INTO runs ({', '.join(STORE_COLUMNS)})"
                                  f" VALUES ({', '.join('?' * len(STORE_COLUMNS))})",
                                  record.row())
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        return cur.rowcount == 1

    def records(self) -> list[RunRecord]:
        """Every stored run, ordered by algorithm and seed."""
        cur = self.db.execute(f"SELECT {', '.join(STORE_COLUMNS)} FROM runs"
                              " ORDER BY algorithm, seed")
        return [RunRecord.from_row(dict(zip(STORE_COLUMNS, row, strict=True))) for row in cur]


def open_store(out_dir: Path, settings: dict[str, Any], force: bool) -> Store:
    """Open or create DIR/campaign.sqlite for these settings, refusing (unless force) one made
    with other settings; with force the old store is kept as campaign.sqlite.old."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / STORE_NAME
    store = Store(path)
    stored = store.settings()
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
            for suffix in ("", "-wal", "-shm"):
                src = out_dir / (STORE_NAME + suffix)
                if src.exists():
                    src.replace(out_dir / (STORE_NAME + ".old" + suffix))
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
