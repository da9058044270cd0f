"""``fleet ingest``: per-flight record files into the store, each one all or nothing.

A file is identified by the SHA-256 of its bytes: one already ingested adds nothing. Otherwise
it is read and checked (:func:`pcm_phm.station.records.split_units`), then, inside one write
transaction, against the store: every unit registered; a flight already stored either with the
same samples (its rows are dropped: nothing new) or refused ("already stored with other data");
the new flights after the unit's last stored sample (the records of a unit arrive in time
order; a backwards one is refused). Its rows are then written, one Parquet part per unit
(atomically, flushed to disk), and the transaction listing them commits: the file is
acknowledged. A refused file is moved aside to ``STORE/rejected/`` beside a ``.reason.txt``;
the others go in.
"""

from __future__ import annotations

import contextlib
import hashlib
import shutil
import sqlite3
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pcm_phm.errors import InputError
from pcm_phm.io import atomic_path
from pcm_phm.station.records import UnitRecords, file_format, read_table, split_units
from pcm_phm.station.store import Store, now_iso


@dataclass
class IngestReport:
    """What an ingest did: ``accepted`` (name, units, flights, rows), ``duplicates`` (names
    of files already in the store, or whose flights all were), ``rejected`` (name, reason,
    where the file was moved)."""

    accepted: list[dict[str, Any]] = field(default_factory=list)
    duplicates: list[str] = field(default_factory=list)
    rejected: list[dict[str, str]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"accepted": self.accepted, "duplicates": self.duplicates,
                "rejected": self.rejected}  # fmt: skip


def file_hash(path: Path) -> str:
    """SHA-256 of the file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _new_flights(conn: sqlite3.Connection, batch: UnitRecords, name: str) -> UnitRecords | None:
    """The part of ``batch`` not stored yet (None if none), checked against the store."""
    registered = conn.execute(
        "SELECT last_time_fh FROM units WHERE unit_id = ?", (batch.unit_id,)
    ).fetchone()
    if registered is None:
        raise InputError(
            "file", name, f"records of registered units; unit {batch.unit_id!r} was never "
            "registered (fleet register UNIT)",
        )  # fmt: skip
    keep = []
    for f in batch.flights:
        stored = conn.execute(
            "SELECT digest FROM flights WHERE unit_id = ? AND flight_id = ?",
            (batch.unit_id, f.flight_id),
        ).fetchone()
        if stored is None:
            keep.append(f)
        elif stored[0] != f.digest:
            raise InputError(
                "file", name, f"new flights; flight {f.flight_id!r} of unit {batch.unit_id!r} is "
                "already stored with other data",
            )  # fmt: skip
    if not keep:
        return None
    last = registered[0]
    if last is not None and keep[0].t_first <= last:
        raise InputError(
            "file", name, f"records after the stored ones; unit {batch.unit_id!r}: flight "
            f"{keep[0].flight_id!r} at {keep[0].t_first:g} fh goes back before its last stored "
            f"sample ({last:g} fh)",
        )  # fmt: skip
    if len(keep) < len(batch.flights):
        ids = pa.array([f.flight_id for f in keep], pa.string())
        rows = batch.rows.filter(pc.is_in(batch.rows.column("flight_id"), value_set=ids))
        return UnitRecords(batch.unit_id, rows, tuple(keep))
    return batch


def _store_file(
    store: Store, conn: sqlite3.Connection, path: Path, digest: str
) -> dict[str, Any] | None:
    """Check and store one file in one transaction; None when it held nothing new."""
    table = read_table(path)
    batches = split_units(table, store.config, path.name)
    with store.transaction(conn):
        if conn.execute("SELECT 1 FROM files WHERE file_hash = ?", (digest,)).fetchone():
            return None
        fresh = [b for b in (_new_flights(conn, b, path.name) for b in batches) if b is not None]
        conn.execute(
            "INSERT INTO files VALUES (?, ?, ?, ?, ?)",
            (digest, path.name, file_format(table), table.num_rows, now_iso()),
        )
        for b in fresh:
            target = store.part_path(b.unit_id, digest, b.t_first)
            target.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(target, fsync=True) as tmp:
                pq.write_table(b.rows, tmp)
            rel = target.relative_to(store.root).as_posix()
            cur = conn.execute(
                "INSERT INTO parts (file_hash, unit_id, path, t_first, t_last, n_rows) "
                "VALUES (?, ?, ?, ?, ?, ?)",
                (digest, b.unit_id, rel, b.t_first, b.t_last, b.rows.num_rows),
            )
            part_id = int(cur.lastrowid or 0)
            conn.executemany(
                "INSERT INTO flights VALUES (?, ?, ?, ?, ?, ?, ?)",
                [(b.unit_id, f.flight_id, part_id, f.t_first, f.t_last, f.n_samples, f.digest)
                 for f in b.flights],
            )  # fmt: skip
            conn.execute(
                "UPDATE units SET last_part_id = ?, last_time_fh = ? WHERE unit_id = ?",
                (part_id, b.t_last, b.unit_id),
            )
        store.log(conn, "ingest", None, f"{path.name} {digest[:16]}: {len(fresh)} part(s)")
    if not fresh:
        return None
    return {
        "name": path.name, "units": [b.unit_id for b in fresh],
        "flights": sum(len(b.flights) for b in fresh),
        "rows": sum(b.rows.num_rows for b in fresh),
    }  # fmt: skip


def _move_aside(store: Store, path: Path, digest: str, reason: str) -> Path:
    target = store.root / "rejected" / path.name
    if target.exists():
        target = target.with_name(f"{path.stem}.{digest[:12]}{path.suffix}")
    note = target.with_name(target.name + ".reason.txt")
    with atomic_path(note) as tmp:
        tmp.write_text(f"{now_iso()} {path}: {reason}\n", encoding="utf-8")
    shutil.move(str(path), str(target))
    return target


def ingest_files(
    store: Store,
    files: Sequence[str | Path],
    on_file: Any = None,
) -> IngestReport:
    """Ingest ``files`` in order (:mod:`module docstring <pcm_phm.station.ingest>`);
    ``on_file(kind, name, detail)`` is called after each (kind ``accepted``, ``duplicate`` or
    ``rejected``), once the file is committed or moved aside."""
    report = IngestReport()
    with contextlib.closing(store.connect()) as conn:
        for f in files:
            path = Path(f)
            if not path.is_file():
                reason = "an existing CSV or Parquet file"
                report.rejected.append({"name": str(path), "reason": reason, "moved_to": ""})
                if on_file:
                    on_file("rejected", str(path), reason)
                continue
            digest = file_hash(path)
            known = conn.execute("SELECT 1 FROM files WHERE file_hash = ?", (digest,)).fetchone()
            try:
                done = None if known else _store_file(store, conn, path, digest)
            except InputError as exc:
                reason = exc.allowed if exc.field == "file" else str(exc)
                moved = _move_aside(store, path, digest, reason)
                with store.transaction(conn):
                    store.log(conn, "reject", None, f"{path.name}: {reason}")
                report.rejected.append({"name": path.name, "reason": reason,
                                        "moved_to": str(moved)})  # fmt: skip
                if on_file:
                    on_file("rejected", path.name, reason)
                continue
            if done is None:
                report.duplicates.append(path.name)
                if on_file:
                    on_file("duplicate", path.name, "nothing new")
            else:
                report.accepted.append(done)
                if on_file:
                    on_file("accepted", path.name, done)
    return report


def stored_records(store: Store, unit_id: str) -> pd.DataFrame:
    """Every stored row of a unit, in time order (its parts concatenated)."""
    with contextlib.closing(store.connect()) as conn:
        paths = [p for (p,) in conn.execute(
            "SELECT path FROM parts WHERE unit_id = ? ORDER BY part_id", (unit_id,))]  # fmt: skip
    frames = [pq.read_table(store.root / p).to_pandas() for p in paths]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
