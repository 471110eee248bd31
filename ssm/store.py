"""The results store of a sweep: one SQLite file, written by the sweep's main process as
cases finish (one transaction per case), so a sweep killed at any moment, even by SIGKILL,
keeps every case it recorded and a rerun of the same command runs only the rest.

The store remembers the experiment's identity (a hash of everything that determines the
results) and refuses to mix in results of another experiment. Every row records the code
that made it (:class:`ssm.provenance.CodeVersion`) and the settings it ran with (the
resolved scenario, kept once per distinct value in the ``settings`` table); rows of a store
written before they were recorded (schema 1) hold neither, and read as unknown.
"""

from __future__ import annotations

import json
import os
import sqlite3
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ssm.file_lock import exclusive_lock
from ssm.validation import ConfigError

SCHEMA_VERSION = 2  # 2: each row's code version and settings (issue 49)


@dataclass(frozen=True)
class ResultRow:
    key: str
    cell: dict[str, Any]
    planner: str
    case: int
    status: str  # completed | vehicle_fault | error | infeasible
    error: str | None
    metrics: dict[str, Any]
    timing: dict[str, Any]
    code: str | None = None  # CodeVersion.to_json() of the code that made it; None: unknown
    settings: str | None = None  # ssm.provenance.settings_text of the scenario it ran


_SETTINGS_TABLE = "CREATE TABLE IF NOT EXISTS settings (hash TEXT PRIMARY KEY, value TEXT NOT NULL)"


@contextmanager
def sweep_lock(path: str | Path) -> Iterator[None]:
    """Hold the store at ``path`` for one sweep: a second sweep on it would run every case
    again (nothing double-counted, the work doubled), so it is refused in one line naming
    the sweep that holds it. An advisory lock on ``PATH.lock``, released by the kernel when
    the holder exits, however it exits (SIGKILL included)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with exclusive_lock(p.with_name(p.name + ".lock"), wait=False) as fd:
        if fd is None:
            raise ConfigError(
                f"another sweep (pid {_holder(p)}) is running on {p}; allowed: wait for it "
                "to finish (then the same command resumes), or another --out")
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        yield


def _holder(store: Path) -> str:
    """The pid the holder of ``store``'s sweep lock wrote into it."""
    try:
        return store.with_name(store.name + ".lock").read_text().strip() or "?"
    except OSError:
        return "?"


def _read_only(p: Path) -> sqlite3.Connection:
    """A connection that writes nothing into the store or beside it. A store no writer has
    open (no -wal file beside it: a finished or committed sweep) is read as immutable, so
    no -wal or -shm file is made, and a folder that cannot be written still reads; a store
    being written (a running or killed sweep left its -wal) is read through the WAL, which
    needs the -shm that sweep made."""
    uri = p.resolve().as_uri()
    live = p.with_name(p.name + "-wal").exists()
    conn = sqlite3.connect(f"{uri}?{'mode=ro' if live else 'immutable=1'}", uri=True,
                           timeout=30)
    conn.execute("SELECT 1 FROM sqlite_master LIMIT 1")
    return conn


class ResultsStore:
    def __init__(self, path: str | Path, conn: sqlite3.Connection) -> None:
        self.path = Path(path)
        self._conn = conn
        self._has_provenance: bool | None = None  # schema 2's columns (looked up once)

    # ------------------------------------------------------------------ opening

    @classmethod
    def create_or_open(cls, path: str | Path, identity: str, experiment: dict) -> ResultsStore:
        """Open the store at ``path`` for the experiment with ``identity``, creating it if
        absent; a store of another experiment, or a file that is not a store, is refused."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        # two openers of a new store found it empty and both created it ("table meta
        # already exists"): opening, the check and the CREATE are one step under an
        # exclusive flock of the file (SQLite's own locks are fcntl ones, independent), so
        # the second waits and finds the first one's tables -- and no two connections race
        # for the WAL switch, which can deadlock until the busy timeout
        with exclusive_lock(p, wait=True):
            return cls._create_or_open(p, identity, experiment)

    @classmethod
    def _create_or_open(cls, p: Path, identity: str, experiment: dict) -> ResultsStore:
        store = cls._connect(p)
        try:
            store._conn.execute("BEGIN IMMEDIATE")
            meta = store._meta()
        except ConfigError:
            store.close()
            raise
        except sqlite3.DatabaseError as exc:
            store.close()
            raise ConfigError(f"{p} is not a results store ({exc})") from None
        if meta is None:
            with store._conn:
                store._conn.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)")
                store._conn.execute(
                    "CREATE TABLE results (key TEXT PRIMARY KEY, cell TEXT NOT NULL, "
                    "planner TEXT NOT NULL, case_index INTEGER NOT NULL, status TEXT NOT NULL, "
                    "error TEXT, metrics TEXT NOT NULL, timing TEXT NOT NULL, "
                    "finished_at REAL NOT NULL, code TEXT, settings TEXT)"
                )
                store._conn.execute(_SETTINGS_TABLE)
                store._conn.executemany(
                    "INSERT INTO meta VALUES (?, ?)",
                    [("schema_version", str(SCHEMA_VERSION)), ("identity", identity),
                     ("experiment", json.dumps(experiment, sort_keys=True)),
                     ("created", time.strftime("%Y-%m-%dT%H:%M:%S%z"))],
                )
        elif meta.get("identity") != identity:
            store._conn.rollback()
            store.close()
            raise ConfigError(
                f"{p} holds results of a different experiment ({meta.get('name', '?')}, "
                f"identity {meta.get('identity', '?')[:12]}, this one {identity[:12]}); "
                "allowed: the same experiment file to resume, or another --out"
            )
        else:  # the same results: take the file's figures, tables and titles as they are now
            with store._conn:
                store._conn.execute("UPDATE meta SET value = ? WHERE key = 'experiment'",
                                    (json.dumps(experiment, sort_keys=True),))
        return store

    def _migrate(self) -> None:
        """Schema 1 to 2, inside the transaction of the first row added (a sweep refused
        before it adds one leaves the store as it was): the provenance columns, empty for
        the rows already there, whose code and settings nobody recorded."""
        c = self._conn
        c.execute("ALTER TABLE results ADD COLUMN code TEXT")
        c.execute("ALTER TABLE results ADD COLUMN settings TEXT")
        c.execute(_SETTINGS_TABLE)
        c.execute("UPDATE meta SET value = '2' WHERE key = 'schema_version'")
        c.execute("INSERT OR REPLACE INTO meta VALUES ('migrated', ?)", (
            f"schema 1 -> 2 on {time.strftime('%Y-%m-%d')}: the "
            f"{c.execute('SELECT COUNT(*) FROM results').fetchone()[0]} rows before hold no "
            "code version or settings (unknown)",))

    @classmethod
    def open_existing(cls, path: str | Path) -> ResultsStore:
        p = Path(path)
        if p.is_dir():
            p = p / "results.sqlite"
        if not p.exists():
            raise ConfigError(f"no results store at {p}; expected the results.sqlite a sweep "
                              "wrote (or its folder)")
        store = cls._connect(p, read_only=True)
        if store._meta() is None:
            store.close()
            raise ConfigError(f"{p} is not a results store (it has no sweep metadata)")
        return store

    @classmethod
    def _connect(cls, p: Path, read_only: bool = False) -> ResultsStore:
        """A connection; ``read_only`` for reading (reports, plots): it changes nothing in
        or beside the file (no WAL switch), so a store in a read-only folder reads."""
        try:
            if read_only:
                conn = _read_only(p)
            else:
                conn = sqlite3.connect(p, timeout=30, isolation_level="DEFERRED")
                conn.execute("PRAGMA journal_mode=WAL")
                conn.execute("PRAGMA synchronous=NORMAL")  # durable across a killed process
        except sqlite3.DatabaseError as exc:
            raise ConfigError(f"{p} is not a results store ({exc})") from None
        return cls(p, conn)

    def _meta(self) -> dict[str, str] | None:
        try:
            tables = {r[0] for r in self._conn.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table'")}
            if not tables:
                return None
            if not {"meta", "results"} <= tables:
                raise ConfigError(f"{self.path} is not a results store (tables {sorted(tables)})")
            meta = dict(self._conn.execute("SELECT key, value FROM meta"))
            exp = json.loads(meta.get("experiment", "{}"))
            meta["name"] = exp.get("name", "?")
            return meta
        except (sqlite3.DatabaseError, json.JSONDecodeError) as exc:
            raise ConfigError(f"{self.path} is not a results store or is corrupt ({exc})") from None

    # ------------------------------------------------------------------ content

    @property
    def experiment(self) -> dict[str, Any]:
        meta = self._meta() or {}
        return json.loads(meta.get("experiment", "{}"))

    def identity(self) -> str | None:
        """The identity of the experiment whose results it holds (:meth:`Experiment.identity`)."""
        return (self._meta() or {}).get("identity")

    def done_keys(self) -> set[str]:
        return {r[0] for r in self._conn.execute("SELECT key FROM results")}

    def add(self, row: ResultRow) -> None:
        """Record one finished case (its own transaction: on disk when this returns)."""
        digest = None
        if row.settings is not None:
            from ssm.provenance import settings_hash

            digest = settings_hash(row.settings)
        with self._conn:
            if not self._provenance:
                self._migrate()
                self._has_provenance = True
            if digest is not None:
                self._conn.execute("INSERT OR IGNORE INTO settings VALUES (?, ?)",
                                   (digest, row.settings))
            self._conn.execute(
                "INSERT OR IGNORE INTO results VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (row.key, json.dumps(row.cell, sort_keys=True), row.planner, row.case,
                 row.status, row.error, json.dumps(row.metrics, sort_keys=True),
                 json.dumps(row.timing, sort_keys=True), time.time(), row.code, digest),
            )

    @property
    def _provenance(self) -> bool:
        """Whether the store records code and settings (schema 2)."""
        if self._has_provenance is None:
            cols = {r[1] for r in self._conn.execute("PRAGMA table_info(results)")}
            self._has_provenance = "code" in cols
        return self._has_provenance

    def rows(self) -> list[ResultRow]:
        """Every row; ``code`` None where unknown, ``settings`` the settings' text."""
        extra = (", r.code, s.value FROM results r LEFT JOIN settings s ON s.hash = r.settings"
                 if self._provenance else ", NULL, NULL FROM results r")
        try:
            cur = self._conn.execute(
                "SELECT r.key, r.cell, r.planner, r.case_index, r.status, r.error, r.metrics, "
                f"r.timing{extra} ORDER BY r.key")
            return [
                ResultRow(k, json.loads(c), p, i, s, e, json.loads(m), json.loads(t), code, st)
                for k, c, p, i, s, e, m, t, code, st in cur
            ]
        except (sqlite3.DatabaseError, json.JSONDecodeError) as exc:
            raise ConfigError(f"{self.path} is corrupt ({exc})") from None

    def provenance(self) -> dict[tuple[str | None, str | None], int]:
        """Rows by (code version's JSON, settings hash); None where unknown."""
        if not self._provenance:
            n = self._conn.execute("SELECT COUNT(*) FROM results").fetchone()[0]
            return {(None, None): n} if n else {}
        return {(c, st): n for c, st, n in self._conn.execute(
            "SELECT code, settings, COUNT(*) FROM results GROUP BY code, settings")}

    def settings_value(self, digest: str) -> str:
        """The settings' text recorded under ``digest``."""
        return self._conn.execute("SELECT value FROM settings WHERE hash = ?",
                                  (digest,)).fetchone()[0]

    def settings_of(self) -> dict[tuple[str, str], set[str | None]]:
        """The settings hashes recorded per (cell, planner)."""
        if not self._provenance:
            return {}
        out: dict[tuple[str, str], set[str | None]] = {}
        for cell, planner, st in self._conn.execute(
                "SELECT DISTINCT cell, planner, settings FROM results"):
            out.setdefault((cell, planner), set()).add(st)
        return out

    def close(self) -> None:
        self._conn.close()
