"""``fleet update``: advance every element that has new records, from its persisted state.

Planning (the parent): for every element (unit, filter element) the parts ingested since its
state was saved and overlapping its installed span; an element whose state went past its
removal (a replacement logged after the records that follow it) is replayed from scratch, as is
every element with ``rebuild``. Work (any executor of :mod:`pcm_phm.campaigns.executors`, one
task an element): load the state, read only those parts, feed their samples in
``[installed, removed)`` after the state's last one, compute the rows, blocks and status
(:mod:`pcm_phm.station.engine`). Commit (the parent, the one writer): per chunk of results one
transaction; an element whose state changed since it was planned (another update, a
replacement) is left for the next update. A kill loses only uncommitted work, which the rerun
redoes from the same states: it ends where an uninterrupted run ends.

Workers read the store themselves (its folder must be reachable from them: the local pool,
or a Dask cluster on the same machine or a shared filesystem).
"""

from __future__ import annotations

import contextlib
import json
import math
import sqlite3
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from pcm_phm._version import __version__
from pcm_phm.campaigns.executors import make_executor
from pcm_phm.campaigns.plans import Task
from pcm_phm.campaigns.storage import ChunkSpec
from pcm_phm.records.hi_model import HIPrior
from pcm_phm.station.config import StationConfig
from pcm_phm.station.engine import (
    StateCodec,
    advance,
    eol_quantiles,
    new_monitor,
    status_of,
)
from pcm_phm.station.records import aggregate, sample_columns
from pcm_phm.station.store import Store, now_iso

KIND = "fleet-update"


@dataclass
class UpdatePlan:
    """The elements to advance, as a plan the campaign executors run (``run_task`` is pure
    given the store's committed state)."""

    root: str
    station: StationConfig
    prior: HIPrior
    tasks: list[Task]
    kind: str = KIND
    extra_manifest: dict[str, Any] = field(default_factory=dict)

    @property
    def config(self) -> dict[str, Any]:
        return dict(json.loads(self.station.to_json()))

    @property
    def master_seed(self) -> int:
        return int(self.station.seed)

    def run_task(self, task: Task) -> pd.DataFrame:
        # one object cell: the result's None/NaN, tuples and bytes travel as they are
        return pd.DataFrame({"result": [run_element(self, task.payload)]})


_CACHE: dict[str, tuple[sqlite3.Connection, StateCodec]] = {}


def _worker_store(plan: UpdatePlan) -> tuple[sqlite3.Connection, StateCodec]:
    """A connection and a codec per worker process and store (made once)."""
    key = f"{plan.root}\x00{id(plan.prior)}"
    if key not in _CACHE:
        conn = sqlite3.connect(f"{plan.root}/station.sqlite", timeout=120.0, isolation_level=None)
        conn.execute("PRAGMA busy_timeout=120000")
        _CACHE[key] = (conn, StateCodec(plan.prior))
    return _CACHE[key]


def read_samples(
    root: str, paths: list[str], cols: list[str], lo: float, hi: float
) -> pd.DataFrame:
    """The samples of the parts ``paths`` with ``lo < time < hi``, in time order (one per time)."""
    parts = [
        pq.ParquetFile(f"{root}/{path}").read(columns=cols, use_threads=False) for path in paths
    ]
    arrays = {
        c: np.concatenate([np.asarray(t.column(c).to_numpy(), dtype=float) for t in parts])
        if parts
        else np.zeros(0)
        for c in cols
    }
    t = arrays[cols[0]]
    keep = (t > lo) & (t < hi)
    return aggregate({c: v[keep] for c, v in arrays.items()})


def run_element(plan: UpdatePlan, work: dict[str, Any]) -> dict[str, Any]:
    """Advance one element (``work``: its planning row); the result the parent commits."""
    conn, codec = _worker_store(plan)
    unit, element = work["unit_id"], int(work["element"])
    row = conn.execute(
        "SELECT version, blob FROM states WHERE unit_id = ? AND element = ?", (unit, element)
    ).fetchone()
    version = int(row[0]) if row else 0
    out: dict[str, Any] = {"unit_id": unit, "element": element, "version": work["version"]}
    if version != work["version"]:
        return {**out, "stale": True}
    rebuild = bool(work["rebuild"])
    monitor = None if rebuild or row is None or row[1] is None else codec.loads(row[1])
    installed = -math.inf if work["installed_at_fh"] is None else float(work["installed_at_fh"])
    removed = math.inf if work["removed_at_fh"] is None else float(work["removed_at_fh"])
    fed = -math.inf if rebuild or work["fed_until_fh"] is None else float(work["fed_until_fh"])
    lo = max(fed, np.nextafter(installed, -math.inf))
    paths = [p for _, p in work["parts"]]
    samples = read_samples(plan.root, paths, sample_columns(plan.station), lo, removed)
    if monitor is None and len(samples):
        monitor = new_monitor(plan.station, plan.prior, unit, element)
    blocks_until = (
        -math.inf if rebuild or work["blocks_until_fh"] is None else work["blocks_until_fh"]
    )
    fed_until = None if rebuild else work["fed_until_fh"]
    rows, blocks, last, quantiles = pd.DataFrame(), pd.DataFrame(), None, None
    if monitor is not None and len(samples):
        adv = advance(monitor, samples, blocks_until)
        rows, blocks = adv.rows, adv.blocks
        fed_until = float(samples["station_time_fh"].iloc[-1])
        if len(blocks):
            blocks_until = float(blocks["time"].iloc[-1])
        if len(rows):
            last = {str(k): v for k, v in rows.iloc[-1].to_dict().items()}
            if adv.last_distribution is not None:
                quantiles = eol_quantiles(adv.last_distribution)
    status = None
    if work["current"]:
        times = None if monitor is None else (monitor.detection_time, monitor.failed_time)
        if last is None and not rebuild:  # no new row: the stored prediction, seen from now
            last, quantiles, _ = _stored_prediction(conn, unit, element)
        data_until = math.nan if fed_until is None else float(fed_until)
        status = status_of(times, last, quantiles, data_until, plan.station)
    parts = [pid for pid, _ in work["parts"]]
    return {
        **out, "stale": False, "rebuild": rebuild,
        "blob": None if monitor is None else codec.dumps(monitor),
        "fed_part_id": max([int(work["fed_part_id"]) if not rebuild else 0, *parts]),
        "fed_until_fh": fed_until, "blocks_until_fh": None if blocks_until == -math.inf else blocks_until,
        "rows": [tuple(r) for r in rows.itertuples(index=False)] if len(rows) else [],
        "blocks": [tuple(r) for r in blocks.itertuples(index=False)] if len(blocks) else [],
        "quiet_until_fh": None if monitor is None else _finite(monitor.quiet_until),
        "status": status, "installed_at_fh": work["installed_at_fh"],
        "removed_at_fh": work["removed_at_fh"],
    }  # fmt: skip


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _stored_prediction(conn: sqlite3.Connection, unit: str, element: int) -> tuple[Any, Any, Any]:
    """The unit's stored status as (last row, EoL quantiles, (detection, failed) times)."""
    r = conn.execute(
        "SELECT time_fh, alarm, confidence, rul_mean_fh, rul_median_fh, rul_p05_fh, rul_p95_fh, "
        "rul_censored_fraction, eol_quantiles_fh, detection_time_fh, failed_time_fh "
        "FROM statuses WHERE unit_id = ? AND element = ?",
        (unit, element),
    ).fetchone()
    if r is None or r[0] is None:
        return None, None, None
    nan = math.nan
    keys = ("time", "alarm", "confidence", "rul_mean", "rul_median", "rul_p05", "rul_p95",
            "rul_censored")  # fmt: skip
    last = {k: (nan if v is None else v) for k, v in zip(keys, r[:8], strict=True)}
    quantiles = None if r[8] is None else np.asarray(json.loads(r[8]), dtype=float)
    return last, quantiles, tuple(nan if v is None else float(v) for v in r[9:11])


def plan_work(
    store: Store, conn: sqlite3.Connection, rebuild: bool, flush: bool = False
) -> tuple[list[dict[str, Any]], list[tuple[str, int, float]]]:
    """The elements with something to do, with what each must read; and the elements whose
    new samples all come before their monitor's ``quiet_until`` (held back, unless ``flush``):
    (unit, element, latest sample [fh])."""
    elements = conn.execute(
        "SELECT e.unit_id, e.element, e.installed_at_fh, e.removed_at_fh, "
        "COALESCE(s.version, 0), COALESCE(s.fed_part_id, 0), s.fed_until_fh, s.blocks_until_fh, "
        "e.element = (SELECT MAX(element) FROM elements x WHERE x.unit_id = e.unit_id), "
        "s.quiet_until_fh, s.blob IS NOT NULL "
        "FROM elements e LEFT JOIN states s ON s.unit_id = e.unit_id AND s.element = e.element "
        "ORDER BY e.unit_id, e.element"
    ).fetchall()
    work, held = [], []
    for (unit, element, inst, rem, version, fed_part, fed_until, blocks_until, current,
         quiet, started) in elements:  # fmt: skip
        redo = rebuild or (rem is not None and fed_until is not None and fed_until >= rem)
        parts = conn.execute(
            "SELECT part_id, path, t_last FROM parts WHERE unit_id = ? AND part_id > ? "
            "AND (? IS NULL OR t_last >= ?) AND (? IS NULL OR t_first < ?) ORDER BY part_id",
            (unit, 0 if redo else fed_part, inst, inst, rem, rem),
        ).fetchall()
        if not parts and not redo:
            continue
        latest = max(float(p[2]) for p in parts) if parts else math.nan
        if not (redo or flush) and started and quiet is not None and latest < quiet:
            held.append((unit, int(element), latest))  # no block closes: nothing to compute
            continue
        work.append({
            "unit_id": unit, "element": int(element), "installed_at_fh": inst, "removed_at_fh": rem,
            "version": int(version), "fed_part_id": int(fed_part), "fed_until_fh": fed_until,
            "blocks_until_fh": blocks_until, "current": bool(current), "rebuild": bool(redo),
            "parts": [(int(p), str(path)) for p, path, _ in parts],
        })  # fmt: skip
    return work, held


STATUS_COLUMNS = (
    "time_fh", "data_until_fh", "alarm", "confidence", "rul_mean_fh", "rul_median_fh",
    "rul_p05_fh", "rul_p95_fh", "rul_censored_fraction", "replace_before_fh", "risk_next_check",
    "risk_next_inspection", "decision", "detection_time_fh", "failed_time_fh", "eol_quantiles_fh",
)  # fmt: skip


def _sql(v: Any) -> Any:
    if isinstance(v, float | np.floating) and not math.isfinite(v):
        return None
    if isinstance(v, np.ndarray):
        return json.dumps([float(x) for x in v])
    return v.item() if isinstance(v, np.generic) else v


def commit(store: Store, conn: sqlite3.Connection, results: list[dict[str, Any]]) -> dict[str, int]:
    """Write the results of one chunk in one transaction (stale ones skipped)."""
    counts = {"elements": 0, "rows": 0, "stale": 0}
    with store.transaction(conn):
        for r in results:
            unit, element = r["unit_id"], r["element"]
            cur = conn.execute(
                "SELECT COALESCE((SELECT version FROM states WHERE unit_id = ? AND element = ?), 0),"
                " (SELECT removed_at_fh FROM elements WHERE unit_id = ? AND element = ?)",
                (unit, element, unit, element),
            ).fetchone()
            if r["stale"] or cur[0] != r["version"] or cur[1] != r["removed_at_fh"]:
                counts["stale"] += 1
                continue
            if r["rebuild"]:
                for table in ("rows", "blocks"):
                    conn.execute(f"DELETE FROM {table} WHERE unit_id = ? AND element = ?",
                                 (unit, element))  # fmt: skip
            conn.execute(
                "INSERT OR REPLACE INTO states VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (unit, element, r["version"] + 1, r["fed_part_id"], r["fed_until_fh"],
                 r["blocks_until_fh"], r["quiet_until_fh"], r["blob"], __version__),
            )  # fmt: skip
            conn.executemany(
                "INSERT OR REPLACE INTO rows VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                [(unit, element, *map(_sql, row)) for row in r["rows"]],
            )
            conn.executemany(
                "INSERT OR REPLACE INTO blocks VALUES (?, ?, ?, ?, ?)",
                [(unit, element, *map(_sql, b)) for b in r["blocks"]],
            )
            if r["status"] is not None:
                s = r["status"]
                conn.execute(
                    f"INSERT OR REPLACE INTO statuses VALUES ({', '.join('?' * 20)})",
                    (unit, element, r["installed_at_fh"], *(_sql(s[c]) for c in STATUS_COLUMNS),
                     now_iso()),
                )  # fmt: skip
            counts["elements"] += 1
            counts["rows"] += len(r["rows"])
    return counts


def refresh_held(store: Store, conn: sqlite3.Connection, held: list[tuple[str, int, float]]) -> int:
    """The statuses of held-back current elements, seen from their latest sample (their
    prediction unchanged, their risks and decision from now); one transaction."""
    n = 0
    with store.transaction(conn):
        for unit, element, latest in held:
            cur = conn.execute("SELECT element FROM statuses WHERE unit_id = ?", (unit,)).fetchone()
            if cur is None or int(cur[0]) != element:
                continue  # an old element: no status
            last, quantiles, times = _stored_prediction(conn, unit, element)
            s = status_of(times, last, quantiles, latest, store.config)
            conn.execute(
                "UPDATE statuses SET data_until_fh = ?, risk_next_check = ?, "
                "risk_next_inspection = ?, decision = ?, updated_at = ? WHERE unit_id = ?",
                (latest, _sql(s["risk_next_check"]), _sql(s["risk_next_inspection"]),
                 s["decision"] if last is not None else "no_data", now_iso(), unit),
            )  # fmt: skip
            n += 1
    return n


def run_update(
    store: Store,
    *,
    workers: int | None = 1,
    scheduler: str | None = None,
    rebuild: bool = False,
    flush: bool = False,
    chunk_size: int | None = None,
    on_commit: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Advance every element with new records; returns counts and timings. ``chunk_size``
    elements are sent to a worker and committed together (default: about four chunks a
    worker, at most 16)."""
    t0 = time.perf_counter()
    executor = make_executor(workers=workers, scheduler=scheduler)
    with store.update_lock(), contextlib.closing(store.connect()) as conn:
        work, held = plan_work(store, conn, rebuild, flush)
        n_held = refresh_held(store, conn, held) if held else 0
        tasks = [Task(i, KIND, w) for i, w in enumerate(work)]
        plan = UpdatePlan(str(store.root), store.config, store.prior, tasks)
        n_workers = 1 if workers is None and scheduler is None else (workers or 8)
        size = chunk_size or max(1, min(16, math.ceil(len(tasks) / (4 * max(1, n_workers)))))
        chunks = [
            ChunkSpec(i, a, min(a + size, len(tasks)))
            for i, a in enumerate(range(0, len(tasks), size))
        ]
        t_plan = time.perf_counter() - t0
        totals = {"elements": 0, "rows": 0, "stale": 0}
        for _, frame in executor.run(plan, chunks):
            counts = commit(store, conn, list(frame["result"]))
            for k in totals:
                totals[k] += counts[k]
            if on_commit is not None:
                on_commit(counts)
    return {
        **totals, "planned": len(tasks), "units": len({w["unit_id"] for w in work}),
        "held": len(held), "held_statuses": n_held,
        "executor": executor.describe(), "plan_s": t_plan,
        "elapsed_s": time.perf_counter() - t0,
    }  # fmt: skip
