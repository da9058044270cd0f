"""The fleet ground station at fleet scale: ingest flight by flight, update daily.

A simulated fleet (:mod:`pcm_phm.station.fleetsim`: the testing database's record columns and
clogging law, lives 1500-4500 fh) of N helicopters flying 600 fh a year on 300 flying days
(2 fh a flight, one flight a day). Every unit's filter is at a random age in [0, 90 %] of its
life when the station starts (a fleet in service: most monitors past their alarm, predicting
at every block): its history since installation is ingested first (one file a unit) and caught
up by one update (the backfill, timed). Then, day after day, each unit's flight comes in as its
own file (``fleet ingest``) and the fleet is updated (``fleet update``). A last "worst day"
ingests two weeks of flights of every unit at once (every monitor then closes a block and
predicts) and updates. Printed per fleet size: ingest and update times, unit-updates per
second, store size, the saved state's size against the element's age, the memory of a daily
update (a fresh process: its RSS once its code is loaded and the peak during the update, early
and late) and the figures extrapolated linearly to 10,000 units.

The backfill of the smallest fleet is run for real; a larger fleet (a multiple of it) is, by
default, that store with every unit copied (records, states, statuses, trends: the same
monitors at the same ages; each copy then gets its own files and updates), so that the default
run fits in about 5 minutes; ``--no-clone`` backfills every size for real (1000 units: about
3 minutes more on 2 cores; its rows/s are those of the base fleet).

    PYTHONPATH=src .venv/bin/python bench/fleet_station.py [--sizes 100,1000] [--days 20,5]
        [--workers 2] [--particles 500] [--no-clone] [--json FILE]

No timed asserts: figures only.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

import pcm_phm
from pcm_phm.features.synthetic import synthetic_test_records, write_database
from pcm_phm.station.fleetsim import simulated_fleet, unit_records
from pcm_phm.station.store import unit_folder

LIVES = (1500.0, 4500.0)  # [fh] the fleet's (and the training histories') lives
FH_PER_FLIGHT = 2.0  # 600 fh a year on 300 flying days
WORST_DAYS = 13  # a fortnight of flights at once: 26 fh, more than a 25-fh block


def _folder_bytes(path: Path) -> tuple[int, int]:
    files = [p for p in path.rglob("*") if p.is_file()]
    return sum(p.stat().st_size for p in files), len(files)


def _write(table: pa.Table, path: Path) -> Path:
    pq.write_table(table, path)
    return path


def _measured_update(store: Path, workers: int) -> dict[str, float]:
    """One daily update in a fresh process: its wall time, its RSS once the code it runs is
    loaded (imports, a monitor run through a prediction) and its peak during the update
    (VmHWM), and its pool workers' peak."""
    code = f"""
import json, resource, time
import numpy as np, pcm_phm
from pcm_phm.station.engine import new_monitor
from pcm_phm.station.store import Store
def vm(key):
    return next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith(key)) / 1024
s = Store({str(store)!r})
m = new_monitor(s.config, s.prior, "warm-up", 0)
t = np.arange(1.0, 3000.0, 2.0)
m.update(t, 4e4 * np.exp(t / 1200.0))  # the filter, its prediction and the similarity: loaded
with open("/proc/self/clear_refs", "w") as fh:
    fh.write("5")  # reset VmHWM to the current RSS
base = vm("VmRSS")
t0 = time.perf_counter()
r = pcm_phm.fleet_update({str(store)!r}, workers={workers})
print(json.dumps({{"s": time.perf_counter() - t0, "elements": r.elements, "held": r.held,
                  "base_mb": base, "peak_mb": vm("VmHWM"),
                  "worker_rss_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}}))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=os.environ.copy())  # fmt: skip
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def _state_sizes(store: Path) -> dict[str, float]:
    """Saved state sizes [kB] against the element's age (fed hours): bounded whatever the age."""
    with sqlite3.connect(store / "station.sqlite") as conn:
        rows = conn.execute(
            "SELECT s.fed_until_fh - COALESCE(e.installed_at_fh, 0.0), length(s.blob) FROM states s "
            "JOIN elements e USING (unit_id, element) WHERE s.blob IS NOT NULL"
        ).fetchall()
    age = np.array([r[0] for r in rows], dtype=float)
    kb = np.array([r[1] for r in rows], dtype=float) / 1e3
    young, old = kb[age < np.percentile(age, 20)], kb[age > np.percentile(age, 80)]
    return {"state_kb_young": float(np.median(young)), "state_kb_old": float(np.median(old)),
            "age_young_fh": float(np.median(age[age < np.percentile(age, 20)])),
            "age_old_fh": float(np.median(age[age > np.percentile(age, 80)])),
            "state_kb_max": float(kb.max())}  # fmt: skip


def clone_units(store: Path, copies: int) -> None:
    """Bench only: add ``copies`` copies of every unit of ``store`` (ids ``UNIT-cK``): its parts
    (files copied), flights, element, state, status, rows and blocks, in one transaction."""
    conn = sqlite3.connect(store / "station.sqlite", isolation_level=None)
    try:
        units = [u for (u,) in conn.execute("SELECT unit_id FROM units ORDER BY unit_id")]
        conn.execute("BEGIN IMMEDIATE")
        for k in range(1, copies + 1):
            for u in units:
                v = f"{u}-c{k}"
                ids = {}
                parts = conn.execute(
                    "SELECT part_id, file_hash, path, t_first, t_last, n_rows FROM parts "
                    "WHERE unit_id = ? ORDER BY part_id", (u,)).fetchall()  # fmt: skip
                for pid, fh, path, t0, t1, n in parts:
                    new = path.replace(f"records/{unit_folder(u)}/", f"records/{unit_folder(v)}/")
                    (store / new).parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(store / path, store / new)
                    cur = conn.execute(
                        "INSERT INTO parts (file_hash, unit_id, path, t_first, t_last, n_rows) "
                        "VALUES (?, ?, ?, ?, ?, ?)", (fh, v, new, t0, t1, n))  # fmt: skip
                    ids[pid] = cur.lastrowid
                reg, last_part, last_t = conn.execute(
                    "SELECT registered_at, last_part_id, last_time_fh FROM units WHERE unit_id = ?",
                    (u,)).fetchone()  # fmt: skip
                conn.execute(
                    "INSERT INTO units VALUES (?, ?, ?, ?)", (v, reg, ids.get(last_part, 0), last_t)
                )
                for f in conn.execute("SELECT * FROM flights WHERE unit_id = ?", (u,)).fetchall():
                    conn.execute("INSERT INTO flights VALUES (?, ?, ?, ?, ?, ?, ?)",
                                 (v, f[1], ids[f[2]], *f[3:]))  # fmt: skip
                for st in conn.execute("SELECT * FROM states WHERE unit_id = ?", (u,)).fetchall():
                    conn.execute("INSERT INTO states VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                                 (v, st[1], st[2], ids.get(st[3], 0), *st[4:]))  # fmt: skip
                for table in ("elements", "statuses", "rows", "blocks"):
                    cols = [c[1] for c in conn.execute(f"PRAGMA table_info({table})")][1:]
                    conn.execute(
                        f"INSERT INTO {table} SELECT ?, {', '.join(cols)} FROM {table} "
                        "WHERE unit_id = ?", (v, u))  # fmt: skip
        conn.execute("COMMIT")
    finally:
        conn.close()


def backfill(n: int, root: Path, args: argparse.Namespace) -> dict[str, Any]:
    """A store of ``n`` units with their histories since installation ingested and caught up."""
    rng = np.random.default_rng([args.seed, n])
    fleet = simulated_fleet(n, args.seed, eol_range_fh=LIVES)
    ages = [int(rng.uniform(0.0, 0.9) * u.eol_fh / FH_PER_FLIGHT) for u in fleet]  # [flights]
    store, inbox = root / f"store-{n}", root / f"inbox-{n}"
    inbox.mkdir()
    t0 = time.perf_counter()
    pcm_phm.fleet_init(store, 70.0, dp_unit="psid", test_db=root / "test-db",
                       units=[u.unit_id for u in fleet], particles=args.particles)  # fmt: skip
    out: dict[str, Any] = {"units": n, "init_s": time.perf_counter() - t0}
    horizon = max(args.days_list) + WORST_DAYS
    tables, files = {}, []
    for u, a in zip(fleet, ages, strict=True):
        rec = pa.Table.from_pandas(unit_records(u, a + horizon, args.seed, FH_PER_FLIGHT),
                                   preserve_index=False)  # fmt: skip
        flight = np.repeat(np.arange(1, a + horizon + 1), 2)  # 2 windows a flight
        tables[u.unit_id] = (rec, flight, a)
        files.append(_write(rec.filter(pa.array(flight <= a)), inbox / f"{u.unit_id}-hist.parquet"))
    t0 = time.perf_counter()
    rep = pcm_phm.fleet_ingest(store, files)
    out["backfill_ingest_s"] = time.perf_counter() - t0
    assert not rep.rejected, rep.rejected[:2]
    t0 = time.perf_counter()
    up = pcm_phm.fleet_update(store, workers=args.workers)
    out["backfill_update_s"] = time.perf_counter() - t0
    out["backfill_rows"] = up.rows
    out["backfill_rows_per_s"] = up.rows / out["backfill_update_s"]
    out["backfill_fh_mean"] = float(np.mean(ages)) * FH_PER_FLIGHT
    return {"store": store, "inbox": inbox, "tables": tables, "figures": out}


def cloned(base: dict[str, Any], n: int, root: Path) -> dict[str, Any]:
    """The base store copied, every unit copied until it has ``n`` (:func:`clone_units`)."""
    m = len(base["tables"])
    store, inbox = root / f"store-{n}", root / f"inbox-{n}"
    shutil.copytree(base["store"], store)
    inbox.mkdir()
    t0 = time.perf_counter()
    clone_units(store, n // m - 1)
    tables = dict(base["tables"])
    for k in range(1, n // m):
        for u, (rec, flight, a) in base["tables"].items():
            col = rec.schema.get_field_index("unit_id")
            tables[f"{u}-c{k}"] = (rec.set_column(col, "unit_id", pa.array([f"{u}-c{k}"] * rec.num_rows)),
                                   flight, a)  # fmt: skip
    figures = {**base["figures"], "units": n, "cloned_from": m, "clone_s": time.perf_counter() - t0}
    return {"store": store, "inbox": inbox, "tables": tables, "figures": figures}


def run_days(ctx: dict[str, Any], days: int, args: argparse.Namespace) -> dict[str, Any]:
    """``days`` of one flight a unit, each ingested as its own file and updated; the worst day."""
    store, inbox, tables = ctx["store"], ctx["inbox"], ctx["tables"]
    n = len(tables)
    out = {**ctx["figures"], "days": days}
    daily: list[dict[str, float]] = []
    for d in range(days):
        files = [
            _write(rec.filter(pa.array(flight == a + d + 1)), inbox / f"{u}-{a + d + 1:05d}.parquet")
            for u, (rec, flight, a) in tables.items()
        ]  # fmt: skip
        t0 = time.perf_counter()
        rep = pcm_phm.fleet_ingest(store, files)
        t_ing = time.perf_counter() - t0
        assert len(rep.accepted) == n, rep.rejected[:2]
        if d in (0, days - 1):  # early and late: a fresh process, its memory
            m = _measured_update(store, args.workers)
            daily.append({"day": d, "ingest_s": t_ing, "update_s": m["s"], "advanced": m["elements"],
                          "held": m["held"], "base_mb": m["base_mb"], "peak_mb": m["peak_mb"],
                          "worker_rss_mb": m["worker_rss_mb"]})  # fmt: skip
        else:
            t0 = time.perf_counter()
            r = pcm_phm.fleet_update(store, workers=args.workers if n >= 500 else 1)
            daily.append({"day": d, "ingest_s": t_ing, "update_s": time.perf_counter() - t0,
                          "advanced": r.elements, "held": r.held})  # fmt: skip
        for f in files:
            f.unlink()
    out["daily"] = daily
    warm = [x["update_s"] for x in daily[1:-1]] or [x["update_s"] for x in daily]
    out["daily_update_s_mean"] = float(np.mean(warm))
    out["daily_update_s_max"] = float(np.max(warm))
    out["daily_ingest_s_mean"] = float(np.mean([x["ingest_s"] for x in daily]))
    out["unit_updates_per_s"] = n / out["daily_update_s_mean"]
    out["advanced_per_day"] = float(np.mean([x["advanced"] for x in daily]))
    out.update(_state_sizes(store))
    # the worst day: two weeks of every unit's flights at once, every monitor closes a block
    files = [
        _write(rec.filter(pa.array((flight > a + days) & (flight <= a + days + WORST_DAYS))),
               inbox / f"{u}-late.parquet")
        for u, (rec, flight, a) in tables.items()
    ]  # fmt: skip
    t0 = time.perf_counter()
    pcm_phm.fleet_ingest(store, files)
    out["worst_day_ingest_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    r = pcm_phm.fleet_update(store, workers=args.workers)
    out["worst_day_update_s"] = time.perf_counter() - t0
    out["worst_day_advanced"] = r.elements
    out["worst_unit_updates_per_s"] = r.elements / out["worst_day_update_s"]
    size, count = _folder_bytes(store)
    out["store_mb"] = size / 1e6
    out["store_files"] = count
    out["sqlite_mb"] = (store / "station.sqlite").stat().st_size / 1e6
    out["store_kb_per_unit_day"] = (
        size / 1e3 / n / (out["backfill_fh_mean"] / FH_PER_FLIGHT + days + WORST_DAYS)
    )
    decisions = pcm_phm.fleet_status(store).to_pandas()["decision"].value_counts()
    out["decisions"] = {str(k): int(v) for k, v in decisions.items()}
    return out


def _print(res: dict[str, Any]) -> None:
    n = res["units"]
    first, last = res["daily"][0], res["daily"][-1]
    print(f"\n=== {n} helicopters, {res['days']} days (+ backfill of {res['backfill_fh_mean']:.0f} "
          f"fh a unit on average, + a fortnight at once) ===")  # fmt: skip
    if "cloned_from" in res:
        print(f"store: the {res['cloned_from']}-unit backfilled store, every unit copied "
              f"({res['clone_s']:.1f} s)")  # fmt: skip
    else:
        print(f"backfill: ingest {res['backfill_ingest_s']:.1f} s, update {res['backfill_update_s']:.1f} s "
              f"({res['backfill_rows']} rows, {res['backfill_rows_per_s']:.0f} rows/s)")  # fmt: skip
    print(f"daily ingest ({n} files): {res['daily_ingest_s_mean']:.2f} s "
          f"({res['daily_ingest_s_mean'] / n * 1e3:.1f} ms a file)")  # fmt: skip
    print(f"daily update of the fleet: {res['daily_update_s_mean']:.2f} s mean, "
          f"{res['daily_update_s_max']:.2f} s max ({res['unit_updates_per_s']:.0f} unit-updates/s; "
          f"{res['advanced_per_day']:.0f} monitors advanced a day, the others held back)")  # fmt: skip
    print(
        f"worst day (every monitor closes a block): {res['worst_day_update_s']:.1f} s for "
        f"{res['worst_day_advanced']} monitors ({res['worst_unit_updates_per_s']:.0f}/s)"
    )
    for x in (first, last):
        print(f"fresh-process daily update, day {x['day']}: {x['update_s']:.1f} s; RSS {x['base_mb']:.0f} MB "
              f"with its code loaded, peak {x['peak_mb']:.0f} MB during the update (+"
              f"{x['peak_mb'] - x['base_mb']:.0f} MB); pool workers' peak {x['worker_rss_mb']:.0f} MB")  # fmt: skip
    print(
        f"saved state: {res['state_kb_young']:.0f} kB for elements {res['age_young_fh']:.0f} fh old, "
        f"{res['state_kb_old']:.0f} kB at {res['age_old_fh']:.0f} fh (max {res['state_kb_max']:.0f} kB)"
    )
    print(f"store: {res['store_mb']:.0f} MB in {res['store_files']} files (SQLite "
          f"{res['sqlite_mb']:.0f} MB), {res['store_kb_per_unit_day']:.1f} kB a unit-day; "
          f"decisions {res['decisions']}")  # fmt: skip


def _extrapolate(results: list[dict[str, Any]], target: int = 10_000) -> dict[str, float]:
    """Linear in the number of units through the two largest fleets measured."""
    a, b = results[-2], results[-1]
    out = {}
    for key in ("daily_update_s_mean", "worst_day_update_s", "daily_ingest_s_mean"):
        slope = (b[key] - a[key]) / (b["units"] - a["units"])
        out[key] = b[key] + slope * (target - b["units"])
    out["store_gb_per_year"] = b["store_kb_per_unit_day"] * target * 300 / 1e6
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="100,1000", help="fleet sizes")
    ap.add_argument("--days", default="20,5", help="flying days simulated per fleet size")
    ap.add_argument("--workers", type=int, default=2, help="update worker processes")
    ap.add_argument("--particles", type=int, default=500, help="particles a filter")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None, metavar="FILE", help="all figures as JSON")
    ap.add_argument("--keep", default=None, metavar="DIR", help="keep the stores in DIR")
    ap.add_argument("--no-clone", action="store_true", help="backfill every fleet size for real")
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    days = [int(x) for x in args.days.split(",")]
    days += [days[-1]] * (len(sizes) - len(days))
    args.days_list = days
    if not args.no_clone and any(n % sizes[0] for n in sizes):
        ap.error("with cloning, every size must be a multiple of the first (or --no-clone)")
    root = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="fleet-station-"))
    root.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    try:
        training = synthetic_test_records(args.seed, histories=30, healthy_histories=0,
                                          step_fh=25.0, eol_range_fh=LIVES)  # fmt: skip
        write_database(root / "test-db", training, "testing", seed=args.seed)
        print(f"{os.cpu_count()} CPUs, {args.workers} update workers, {args.particles} particles")
        stores = [backfill(sizes[0], root, args)]
        for n in sizes[1:]:
            stores.append(backfill(n, root, args) if args.no_clone else cloned(stores[0], n, root))
        results = []
        for ctx, d in zip(stores, days, strict=True):
            results.append(run_days(ctx, d, args))
            _print(results[-1])
        report: dict[str, Any] = {"results": results, "total_s": time.perf_counter() - t_all}
        if len(results) >= 2:
            ext = _extrapolate(results)
            report["extrapolated_10000"] = ext
            print(f"\n=== 10,000 helicopters, extrapolated linearly from {sizes[-2]} and "
                  f"{sizes[-1]} ===\ndaily update {ext['daily_update_s_mean']:.1f} s, worst day "
                  f"{ext['worst_day_update_s']:.0f} s, daily ingest {ext['daily_ingest_s_mean']:.0f} s, "
                  f"store {ext['store_gb_per_year']:.1f} GB a year")  # fmt: skip
        print(f"\ntotal {report['total_s']:.0f} s")
        if args.json:
            Path(args.json).write_text(json.dumps(report, indent=2))
    finally:
        if not args.keep:
            shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
