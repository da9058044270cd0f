"""Database folders: a JSON manifest plus atomically written Parquet chunks.

A database is one folder::

    DIR/manifest.json            identity (kind, config, config_hash, seed), progress, extras
    DIR/data/part-00000.parquet  chunk 0 = tasks [0, chunk_size) of the plan, in task order
    DIR/data/part-00001.parquet  chunk 1 = tasks [chunk_size, 2 chunk_size), ...

so that ``pandas.read_parquet(DIR + "/data")`` reads the whole table, in task order (pyarrow lists
the files sorted by name). A chunk's content is fixed by the plan and the chunk size, never by
timing, so a resumed or distributed build writes byte-for-byte the same records.

Crash safety: every file is written under a hidden name in its final folder (``.part-...tmp``,
which pyarrow ignores because it starts with ``.``), flushed with ``fsync`` and renamed with
:func:`os.replace`, so a half-written chunk or manifest never exists under its real name. The
chunk files are the source of truth for progress: each carries its identity (config hash, seed,
chunk index, task range, row count) in the Parquet key-value metadata, and a resumed build
keeps exactly the chunks whose identity matches. The manifest mirrors that progress for readers.

One build at a time: a build holds an exclusive POSIX lock (``lockf``) on ``DIR/.lock``.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import math
import os
import re
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pcm_phm._version import __version__
from pcm_phm.errors import InputError
from pcm_phm.io import atomic_path

try:  # POSIX only; elsewhere concurrent builds are simply not detected
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "DATA_DIR",
    "FORMAT",
    "MANIFEST_NAME",
    "ChunkSpec",
    "DatabaseFolder",
    "canonical_json",
    "chunk_filename",
    "chunk_specs",
    "config_hash",
    "default_chunk_size",
    "read_manifest",
]

FORMAT = "pcm-phm-database/1"
MANIFEST_NAME = "manifest.json"
DATA_DIR = "data"
LOCK_NAME = ".lock"
MAX_CHUNKS = 99_999  # five digits keep the name order equal to the chunk order
_META_KEY = b"pcm_phm"
_CHUNK_RE = re.compile(r"^part-(\d{5})\.parquet$")
# Keys the engine owns; a plan's extra_manifest may not override them.
_RESERVED = frozenset(
    {
        "format",
        "kind",
        "config",
        "config_hash",
        "seed",
        "package_version",
        "created",
        "updated",
        "complete",
        "n_records",
        "n_tasks",
        "chunk_size",
        "n_chunks",
        "chunks_done",
        "builds",
    }
)


# --------------------------------------------------------------------------------------------
# identity
# --------------------------------------------------------------------------------------------
def _json_default(obj: Any) -> Any:
    """Turn NumPy scalars/arrays (and paths) into plain JSON values."""
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON-serialisable")


def canonical_json(obj: Any) -> str:
    """Canonical JSON text of ``obj``: sorted keys, no spaces, ASCII, no NaN.

    >>> canonical_json({"b": 1, "a": [1.5, "x"]})
    '{"a":[1.5,"x"],"b":1}'
    """
    return json.dumps(
        obj,
        sort_keys=True,
        separators=(",", ":"),
        ensure_ascii=True,
        allow_nan=False,
        default=_json_default,
    )


def config_hash(kind: str, config: dict[str, Any]) -> str:
    """SHA-256 (hex) of the canonical JSON of ``{"kind": kind, "config": config}``."""
    text = canonical_json({"kind": kind, "config": config})
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def now_iso() -> str:
    """Current UTC time, ISO 8601 to the second."""
    return datetime.now(UTC).isoformat(timespec="seconds")


# --------------------------------------------------------------------------------------------
# chunks
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ChunkSpec:
    """One chunk: the consecutive tasks ``[start, stop)`` of a plan, stored in one file."""

    index: int  # chunk number, 0..n_chunks-1 [-]
    start: int  # first task index [-]
    stop: int  # one past the last task index [-]

    @property
    def n_tasks(self) -> int:
        """Number of tasks in the chunk [-]."""
        return self.stop - self.start

    @property
    def filename(self) -> str:
        """File name of the chunk under ``data/``."""
        return chunk_filename(self.index)


def chunk_filename(index: int) -> str:
    """Name of chunk ``index``: ``part-NNNNN.parquet``.

    >>> chunk_filename(7)
    'part-00007.parquet'
    """
    return f"part-{index:05d}.parquet"


def default_chunk_size(n_tasks: int) -> int:
    """Chunk size fixed by the plan alone: about 100 chunks, at most 500 tasks each.

    >>> default_chunk_size(4200), default_chunk_size(60), default_chunk_size(0)
    (42, 1, 1)
    """
    return max(1, min(500, math.ceil(n_tasks / 100)))


def chunk_specs(n_tasks: int, chunk_size: int) -> list[ChunkSpec]:
    """Split tasks ``0..n_tasks-1`` into consecutive chunks of ``chunk_size`` (last one shorter).

    >>> [(c.start, c.stop) for c in chunk_specs(5, 2)]
    [(0, 2), (2, 4), (4, 5)]
    """
    if chunk_size < 1:
        raise InputError("chunk_size", chunk_size, "an integer >= 1")
    n_chunks = math.ceil(n_tasks / chunk_size)
    if n_chunks > MAX_CHUNKS:
        raise InputError(
            "chunk_size",
            chunk_size,
            f"a size giving at most {MAX_CHUNKS} chunks for {n_tasks} tasks",
        )
    return [
        ChunkSpec(i, i * chunk_size, min(n_tasks, (i + 1) * chunk_size)) for i in range(n_chunks)
    ]


# --------------------------------------------------------------------------------------------
# atomic files
# --------------------------------------------------------------------------------------------
def _atomic_path(final: Path) -> contextlib.AbstractContextManager[Path]:
    """:func:`pcm_phm.io.atomic_path` as a database writes: a hidden ``.NAME.XXXXXXXX.tmp``
    (the leftover name :meth:`DatabaseFolder.scan` removes), shared permissions, fsync."""
    return atomic_path(final, temp_suffix=".tmp", fsync=True)


def _write_json_atomic(path: Path, obj: dict[str, Any]) -> None:
    text = json.dumps(obj, indent=2, sort_keys=False, allow_nan=False, default=_json_default)
    with _atomic_path(path) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")


def read_manifest(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The manifest of the database folder ``path``, or None if it holds no pcm-phm manifest."""
    file = Path(path) / MANIFEST_NAME
    try:
        manifest = json.loads(file.read_text(encoding="utf-8"))
    except (FileNotFoundError, NotADirectoryError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        return None
    return manifest


def _is_own_leftover(name: str) -> bool:
    """Files the engine itself may leave in a folder that has no manifest yet."""
    return name == LOCK_NAME or (name.startswith(f".{MANIFEST_NAME}.") and name.endswith(".tmp"))


# --------------------------------------------------------------------------------------------
# the folder
# --------------------------------------------------------------------------------------------
class DatabaseFolder:
    """A database folder opened for building: holds the lock and the manifest in memory.

    Use :meth:`open_for_build` (a context manager); it creates, validates, resumes or (with
    ``overwrite``) replaces the folder, and releases the lock on exit.
    """

    def __init__(self, path: Path, manifest: dict[str, Any]) -> None:
        self.path = path
        self.manifest = manifest
        self.chunks = chunk_specs(manifest["n_tasks"], manifest["chunk_size"])
        self.chunk_rows: dict[int, int] = {}  # valid chunks on disk -> number of records
        self.removed_invalid: list[str] = []  # chunk files dropped because they did not match
        self._schema: pa.Schema | None = None

    @property
    def data_dir(self) -> Path:
        """Folder of the chunk files."""
        return self.path / DATA_DIR

    # -- opening ------------------------------------------------------------------------------
    @classmethod
    @contextlib.contextmanager
    def open_for_build(
        cls,
        path: str | os.PathLike[str],
        *,
        kind: str,
        config: dict[str, Any],
        seed: int,
        n_tasks: int,
        chunk_size: int | None = None,
        extra_manifest: dict[str, Any] | None = None,
        overwrite: bool = False,
    ) -> Iterator[DatabaseFolder]:
        """Open (create, resume or replace) the database folder ``path`` for a build.

        Refuses (:class:`InputError`) a path that is a file, a non-empty folder that is not a
        pcm-phm database (even with ``overwrite``: nothing but a database is ever deleted), a
        database of another kind/config/seed unless ``overwrite``, a chunk size other than the
        one a partial database was started with, and a folder another build holds. With
        ``overwrite`` an existing database is always rebuilt from scratch.
        """
        root = Path(path)
        if root.exists() and not root.is_dir():
            raise InputError("out", str(root), "a folder (this path is a file)")
        extra = dict(extra_manifest or {})
        clash = sorted(_RESERVED.intersection(extra))
        if clash:
            raise ValueError(f"plan.extra_manifest may not set the engine's keys {clash}")
        digest = config_hash(kind, config)
        canonical_json(extra)  # fail early on values JSON cannot hold
        root.mkdir(parents=True, exist_ok=True)

        existing = read_manifest(root)
        if existing is None:
            stray = sorted(p.name for p in root.iterdir() if not _is_own_leftover(p.name))
            if stray:
                shown = ", ".join(stray[:5]) + (", ..." if len(stray) > 5 else "")
                raise InputError(
                    "out",
                    str(root),
                    f"an empty folder or a pcm-phm database; this folder holds other files "
                    f"({shown}) and is never deleted, even with overwrite",
                )

        with _lock(root):
            existing = read_manifest(root)  # re-read under the lock
            on_disk = json.loads(canonical_json(existing)) if existing is not None else None
            if existing is not None:
                same = (
                    existing.get("kind") == kind
                    and existing.get("config_hash") == digest
                    and existing.get("seed") == seed
                    and existing.get("n_tasks") == n_tasks
                )
                if not same and not overwrite:
                    raise InputError(
                        "out",
                        str(root),
                        "an empty folder or a database of the same configuration; it holds a "
                        f"{existing.get('kind')} database with config_hash "
                        f"{str(existing.get('config_hash'))[:12]} and seed {existing.get('seed')}, "
                        f"this build is {kind} with config_hash {digest[:12]} and seed {seed} "
                        "(use --overwrite / overwrite=True to replace it)",
                    )
                if overwrite:  # data first, so a crash midway leaves the old manifest
                    shutil.rmtree(root / DATA_DIR, ignore_errors=True)
                    existing = on_disk = None
            if existing is not None:
                if chunk_size is not None and chunk_size != existing["chunk_size"]:
                    raise InputError(
                        "chunk_size",
                        chunk_size,
                        f"{existing['chunk_size']}, the chunk size this database was started "
                        "with (or leave it unset)",
                    )
                manifest = existing
                manifest.update(extra)
            else:
                size = default_chunk_size(n_tasks) if chunk_size is None else int(chunk_size)
                n_chunks = len(chunk_specs(n_tasks, size))
                now = now_iso()
                manifest = {
                    "format": FORMAT,
                    "kind": kind,
                    "config": config,
                    "config_hash": digest,
                    "seed": seed,
                    "package_version": __version__,
                    "created": now,
                    "updated": now,
                    "complete": False,
                    "n_records": 0,
                    "n_tasks": n_tasks,
                    "chunk_size": size,
                    "n_chunks": n_chunks,
                    "chunks_done": [],
                    **extra,
                }
            folder = cls(root, manifest)
            folder.data_dir.mkdir(exist_ok=True)
            folder.scan()
            if json.loads(canonical_json(folder.manifest)) != on_disk:  # untouched if up to date
                folder.write_manifest()
            yield folder

    # -- progress -----------------------------------------------------------------------------
    def _expected_meta(self, spec: ChunkSpec) -> dict[str, Any]:
        return {
            "config_hash": self.manifest["config_hash"],
            "seed": self.manifest["seed"],
            "chunk": spec.index,
            "start": spec.start,
            "stop": spec.stop,
        }

    def scan(self) -> dict[int, int]:
        """Find the valid chunks on disk; remove leftovers and chunks that do not match.

        Returns ``{chunk index: number of records}``; raises :class:`InputError` if ``data/``
        holds files that are not chunks (they would be read as part of the table).
        """
        by_name = {spec.filename: spec for spec in self.chunks}
        self.chunk_rows = {}
        foreign: list[str] = []
        for file in sorted(self.data_dir.iterdir()):
            name = file.name
            if name.startswith(".") and name.endswith(".tmp"):  # a write cut short
                file.unlink(missing_ok=True)
                continue
            spec = by_name.get(name)
            if spec is None:
                foreign.append(name)
                continue
            n_rows = self._valid_rows(file, spec)
            if n_rows is None:
                file.unlink(missing_ok=True)
                self.removed_invalid.append(name)
            else:
                self.chunk_rows[spec.index] = n_rows
        if foreign:
            shown = ", ".join(foreign[:5]) + (", ..." if len(foreign) > 5 else "")
            raise InputError(
                "out",
                str(self.path),
                f"a database whose data/ holds only its chunk files; found {shown} "
                "(remove them, or use --overwrite to rebuild)",
            )
        self._sync_progress()
        return dict(self.chunk_rows)

    def _valid_rows(self, file: Path, spec: ChunkSpec) -> int | None:
        try:
            meta = pq.read_metadata(file)
            own = json.loads((meta.metadata or {})[_META_KEY])
        except (OSError, KeyError, ValueError, pa.ArrowException):
            return None
        expected = self._expected_meta(spec)
        if any(own.get(k) != v for k, v in expected.items()) or own.get("n_rows") != meta.num_rows:
            return None
        return int(meta.num_rows)

    def _sync_progress(self) -> None:
        done = sorted(self.chunk_rows)
        self.manifest["chunks_done"] = done
        self.manifest["n_records"] = int(sum(self.chunk_rows.values()))
        self.manifest["complete"] = len(done) == len(self.chunks)

    @property
    def pending(self) -> list[ChunkSpec]:
        """Chunks still to be computed, in order."""
        return [spec for spec in self.chunks if spec.index not in self.chunk_rows]

    @property
    def complete(self) -> bool:
        """True when every chunk is on disk."""
        return not self.pending

    # -- writing ------------------------------------------------------------------------------
    def _reference_schema(self) -> pa.Schema | None:
        if self._schema is None and self.chunk_rows:
            first = self.data_dir / chunk_filename(min(self.chunk_rows))
            self._schema = pq.read_schema(str(first)).remove_metadata()
        return self._schema

    def write_chunk(self, spec: ChunkSpec, frame: pd.DataFrame) -> int:
        """Write the records of chunk ``spec`` atomically, update the manifest; return the row count.

        Columns keep the types of the chunks already written (a safe cast, or an error naming
        the columns when the plan returned inconsistent types).
        """
        table = pa.Table.from_pandas(frame, preserve_index=False)
        reference = self._reference_schema()
        pandas_meta = dict(table.schema.metadata or {})
        if reference is not None and not table.schema.remove_metadata().equals(reference):
            try:
                table = table.select(reference.names).cast(reference)
            except (KeyError, pa.ArrowException) as exc:
                raise ValueError(
                    f"chunk {spec.index} has columns {table.schema.remove_metadata()} that do not "
                    f"match the database's {reference}: the plan returned inconsistent records"
                ) from exc
        own = {**self._expected_meta(spec), "n_rows": table.num_rows}
        pandas_meta[_META_KEY] = canonical_json(own).encode("ascii")
        table = table.replace_schema_metadata(pandas_meta)
        final = self.data_dir / spec.filename
        with _atomic_path(final) as tmp:
            pq.write_table(table, str(tmp))
        if self._schema is None:
            self._schema = table.schema.remove_metadata()
        self.chunk_rows[spec.index] = table.num_rows
        self.write_manifest()
        return table.num_rows

    def record_build(self, entry: dict[str, Any]) -> None:
        """Append one build's facts (executor, seconds, chunks written) to ``builds``."""
        self.manifest.setdefault("builds", []).append(entry)
        self.write_manifest()

    def write_manifest(self) -> None:
        """Write the manifest atomically with the current progress."""
        self._sync_progress()
        self.manifest["updated"] = now_iso()
        _write_json_atomic(self.path / MANIFEST_NAME, self.manifest)


@contextlib.contextmanager
def _lock(root: Path) -> Iterator[None]:
    """Exclusive, non-blocking lock on ``root/.lock`` for the duration of a build.

    A POSIX record lock (``lockf``): held by this process only, not by the worker processes it
    forks, and released by the kernel however the process ends.
    """
    if fcntl is None:  # pragma: no cover
        yield
        return
    with open(root / LOCK_NAME, "a+b") as fh:
        try:
            fcntl.lockf(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EACCES, errno.EAGAIN):
                raise
            raise InputError(
                "out", str(root), "a folder no other build is writing to right now"
            ) from None
        try:
            yield
        finally:
            fcntl.lockf(fh.fileno(), fcntl.LOCK_UN)
