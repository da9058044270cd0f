"""The ground station's store: Parquet for the records, SQLite for everything that changes.

Layout of a store folder::

    STORE/station.sqlite        units, elements (the replacement log), ingested files and their
                                parts, flights, each element's monitor state, statuses, the
                                rows and blocks of every element (trends), the action log;
                                WAL mode: a dashboard reads while an update writes
    STORE/records/UNIT/*.parquet  one file per (ingested file, unit): the rows as received,
                                plus the station's sample columns; named by the time of their
                                first sample and the content hash of the ingested file
    STORE/rejected/             refused files, each beside a NAME.reason.txt
    STORE/update.lock           held (flock) by the one running update

Every change is one SQLite transaction (``BEGIN IMMEDIATE``, ``synchronous=FULL``): a record
part is written (atomically, :func:`pcm_phm.io.atomic_path`) before the transaction that lists
it commits, so a kill at any point leaves either the file unlisted (an orphan the next ingest of
the same file overwrites) or both; a unit's new state, status, rows and blocks commit together.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import fcntl
import os
import pickle
import sqlite3
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import quote

from pcm_phm._version import __version__
from pcm_phm.errors import InputError
from pcm_phm.records.hi_model import HIPrior
from pcm_phm.station.config import StationConfig

DB_NAME = "station.sqlite"
FORMAT = "pcm-phm-station/1"

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS prior (id INTEGER PRIMARY KEY CHECK (id = 1), blob BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS units (
    unit_id TEXT PRIMARY KEY, registered_at TEXT NOT NULL, last_part_id INTEGER NOT NULL DEFAULT 0,
    last_time_fh REAL);
CREATE TABLE IF NOT EXISTS elements (
    unit_id TEXT NOT NULL, element INTEGER NOT NULL, installed_at_fh REAL,
    removed_at_fh REAL, logged_at TEXT NOT NULL, note TEXT,
    PRIMARY KEY (unit_id, element));
CREATE TABLE IF NOT EXISTS files (
    file_hash TEXT PRIMARY KEY, name TEXT NOT NULL, format TEXT NOT NULL, n_rows INTEGER NOT NULL,
    ingested_at TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS parts (
    part_id INTEGER PRIMARY KEY AUTOINCREMENT, file_hash TEXT NOT NULL, unit_id TEXT NOT NULL,
    path TEXT NOT NULL, t_first REAL NOT NULL, t_last REAL NOT NULL, n_rows INTEGER NOT NULL);
CREATE INDEX IF NOT EXISTS parts_unit ON parts (unit_id, part_id);
CREATE TABLE IF NOT EXISTS flights (
    unit_id TEXT NOT NULL, flight_id TEXT NOT NULL, part_id INTEGER NOT NULL,
    t_first REAL NOT NULL, t_last REAL NOT NULL, n_samples INTEGER NOT NULL, digest TEXT NOT NULL,
    PRIMARY KEY (unit_id, flight_id));
CREATE TABLE IF NOT EXISTS states (
    unit_id TEXT NOT NULL, element INTEGER NOT NULL, version INTEGER NOT NULL,
    fed_part_id INTEGER NOT NULL, fed_until_fh REAL, blocks_until_fh REAL, quiet_until_fh REAL,
    blob BLOB, package_version TEXT NOT NULL, PRIMARY KEY (unit_id, element));
CREATE TABLE IF NOT EXISTS statuses (
    unit_id TEXT PRIMARY KEY, element INTEGER NOT NULL, installed_at_fh REAL, time_fh REAL,
    data_until_fh REAL, alarm INTEGER, confidence REAL, rul_mean_fh REAL, rul_median_fh REAL,
    rul_p05_fh REAL, rul_p95_fh REAL, rul_censored_fraction REAL, replace_before_fh REAL,
    risk_next_check REAL, risk_next_inspection REAL, decision TEXT NOT NULL,
    detection_time_fh REAL, failed_time_fh REAL, eol_quantiles_fh TEXT, updated_at TEXT);
CREATE TABLE IF NOT EXISTS rows (
    unit_id TEXT NOT NULL, element INTEGER NOT NULL, time_fh REAL NOT NULL, alarm INTEGER,
    confidence REAL, rul_mean_fh REAL, rul_median_fh REAL, rul_p05_fh REAL, rul_p95_fh REAL,
    rul_censored_fraction REAL, PRIMARY KEY (unit_id, element, time_fh));
CREATE TABLE IF NOT EXISTS blocks (
    unit_id TEXT NOT NULL, element INTEGER NOT NULL, time_fh REAL NOT NULL, dp_pa REAL,
    hi_pa REAL, PRIMARY KEY (unit_id, element, time_fh));
CREATE TABLE IF NOT EXISTS log (
    id INTEGER PRIMARY KEY AUTOINCREMENT, at TEXT NOT NULL, action TEXT NOT NULL,
    unit_id TEXT, detail TEXT);
"""


def now_iso() -> str:
    """The current UTC time, ISO 8601 to the second."""
    return _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat()


def unit_folder(unit_id: str) -> str:
    """A unit's folder name under ``records/`` (its id, percent-encoded where unsafe).

    >>> unit_folder("F-HAB/2")
    'F-HAB%2F2'
    """
    return quote(unit_id, safe="-_.") or "%00"


class Store:
    """An open store folder (:func:`create` one, or open an existing one with ``Store(path)``).

    Parameters
    ----------
    root : path
        The store folder.
    """

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root)
        db = self.root / DB_NAME
        if not db.is_file():
            raise InputError("store", str(root), "a station store folder (made by fleet init)")
        with contextlib.closing(self.connect()) as conn:
            meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
        if meta.get("format") != FORMAT:
            raise InputError("store", str(root), f"a store of format {FORMAT}")
        self.meta = meta
        self.config = StationConfig.from_json(meta["config"])
        self._prior: HIPrior | None = None

    # -------------------------------------------------------------------------- connections
    def connect(self) -> sqlite3.Connection:
        """A connection in autocommit mode (explicit transactions, :meth:`transaction`), WAL."""
        conn = sqlite3.connect(self.root / DB_NAME, timeout=120.0, isolation_level=None)
        conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA synchronous=FULL")
        conn.execute("PRAGMA busy_timeout=120000")
        return conn

    @staticmethod
    @contextlib.contextmanager
    def transaction(conn: sqlite3.Connection) -> Iterator[sqlite3.Connection]:
        """One write transaction (``BEGIN IMMEDIATE``): committed if the block succeeds."""
        conn.execute("BEGIN IMMEDIATE")
        try:
            yield conn
        except BaseException:
            conn.execute("ROLLBACK")
            raise
        conn.execute("COMMIT")

    @contextlib.contextmanager
    def update_lock(self) -> Iterator[None]:
        """Hold ``update.lock``: one update at a time (released by the OS if the process dies)."""
        with open(self.root / "update.lock", "a+b") as fh:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise InputError(
                    "store", str(self.root), "a store no other fleet update is running on"
                ) from None
            try:
                yield
            finally:
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)

    # -------------------------------------------------------------------------------- prior
    @property
    def prior(self) -> HIPrior:
        """The prior learnt at ``fleet init`` (loaded once)."""
        if self._prior is None:
            with contextlib.closing(self.connect()) as conn:
                (blob,) = conn.execute("SELECT blob FROM prior WHERE id = 1").fetchone()
            self._prior = pickle.loads(blob)
        return self._prior

    # -------------------------------------------------------------------------------- paths
    def part_path(self, unit_id: str, file_hash: str, t_first: float) -> Path:
        """Where a unit's part of an ingested file lives (relative paths are stored)."""
        return (
            self.root
            / "records"
            / unit_folder(unit_id)
            / f"{t_first:012.3f}-{file_hash[:16]}.parquet"
        )

    def units(self, conn: sqlite3.Connection) -> list[str]:
        """The registered units, sorted."""
        return [u for (u,) in conn.execute("SELECT unit_id FROM units ORDER BY unit_id")]

    def log(self, conn: sqlite3.Connection, action: str, unit_id: str | None, detail: str) -> None:
        """Append to the action log (inside the caller's transaction)."""
        conn.execute(
            "INSERT INTO log (at, action, unit_id, detail) VALUES (?, ?, ?, ?)",
            (now_iso(), action, unit_id, detail),
        )


def create(
    root: str | os.PathLike[str],
    config: StationConfig,
    prior: HIPrior,
    training: dict[str, Any],
) -> Store:
    """Create a store folder (refused if it already holds one): settings, prior, empty tables.

    The database is written under a temporary name and renamed into place last, so an
    interrupted ``init`` leaves no half-made store."""
    import json

    folder = Path(root)
    if (folder / DB_NAME).exists():
        raise InputError("store", str(root), "a folder without a store (this one has one)")
    folder.mkdir(parents=True, exist_ok=True)
    for sub in ("records", "rejected"):
        (folder / sub).mkdir(exist_ok=True)
    tmp = folder / f".{DB_NAME}.init-{os.getpid()}"
    with contextlib.suppress(FileNotFoundError):
        tmp.unlink()
    conn = sqlite3.connect(tmp, isolation_level=None)
    try:
        conn.executescript(SCHEMA)
        meta = {
            "format": FORMAT,
            "config": config.to_json(),
            "created": now_iso(),
            "package_version": __version__,
            "training": json.dumps(training, sort_keys=True),
        }
        conn.execute("BEGIN")
        conn.executemany("INSERT INTO meta VALUES (?, ?)", sorted(meta.items()))
        conn.execute("INSERT INTO prior VALUES (1, ?)", (pickle.dumps(prior, protocol=5),))
        conn.execute("COMMIT")
    finally:
        conn.close()
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, folder / DB_NAME)
    return Store(folder)
