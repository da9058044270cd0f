"""The fleet ground station at fleet scale: ingest flight by flight, update daily.

A simulated fleet (:mod:`pcm_phm.station.fleetsim`: the testing database's record columns and
clogging law, lives 1500-4500 fh) of N helicopters flying 600 fh a year on 300 flying days
(2 fh a flight, one flight a day). Every unit's filter is at a random age in [0, 90 %] of its
life when the station starts: its history since installation is ingested first (one file a
unit) and caught up by one update (the backfill, timed). Then, day after day, each unit's
flight comes in as its own file (``fleet ingest``) and the fleet is updated (``fleet update``).
A last "worst day" ingests two weeks of flights of every unit at once (every monitor then
closes a block and predicts) and updates. Printed per fleet size: ingest and update times,
unit-updates per second, store size, peak memory of a daily update (a fresh process: RSS of
the updating process and its workers, early and late, to show it does not grow with the
history), and the figures extrapolated linearly to 10,000 units.

    PYTHONPATH=src .venv/bin/python bench/fleet_station.py [--sizes 100,1000] [--days 40,8]
        [--workers 2] [--particles 500] [--json FILE]

No timed asserts: figures only (the default run takes about 5 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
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
    """One daily update in a fresh process: its wall time and peak RSS (itself and its pool)."""
    code = (
        "import json, resource, sys, time, pcm_phm\n"
        "t = time.perf_counter()\n"
        f"r = pcm_phm.fleet_update({str(store)!r}, workers={workers})\n"
        "self_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024\n"
        "kids_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024\n"
        "print(json.dumps({'s': time.perf_counter() - t, 'elements': r.elements,"
        " 'held': r.held, 'rss_mb': self_mb, 'worker_rss_mb': kids_mb}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=os.environ.copy())  # fmt: skip
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def run_size(n: int, days: int, root: Path, args: argparse.Namespace) -> dict[str, Any]:
    rng = np.random.default_rng([args.seed, n])
    fleet = simulated_fleet(n, args.seed, eol_range_fh=LIVES)
    ages = [int(rng.uniform(0.0, 0.9) * u.eol_fh / FH_PER_FLIGHT) for u in fleet]  # [flights]
    store, inbox = root / f"store-{n}", root / f"inbox-{n}"
    inbox.mkdir()
    t0 = time.perf_counter()
    pcm_phm.fleet_init(store, 70.0, dp_unit="psid", test_db=root / "test-db",
                       units=[u.unit_id for u in fleet], particles=args.particles)  # fmt: skip
    out: dict[str, Any] = {"units": n, "days": days, "init_s": time.perf_counter() - t0}
    tables, backlog = [], []
    for u, a in zip(fleet, ages, strict=True):
        rec = pa.Table.from_pandas(
            unit_records(u, a + days + WORST_DAYS, args.seed, FH_PER_FLIGHT), preserve_index=False
        )
        flight = np.repeat(np.arange(1, a + days + WORST_DAYS + 1), 2)  # 2 windows a flight
        tables.append((rec, flight))
        backlog.append(_write(rec.filter(pa.array(flight <= a)), inbox / f"{u.unit_id}-hist.parquet"))
    t0 = time.perf_counter()
    rep = pcm_phm.fleet_ingest(store, backlog)
    out["backfill_ingest_s"] = time.perf_counter() - t0
    assert not rep.rejected, rep.rejected[:2]
    t0 = time.perf_counter()
    up = pcm_phm.fleet_update(store, workers=args.workers)
    out["backfill_update_s"] = time.perf_counter() - t0
    out["backfill_rows"] = up.rows
    out["backfill_rows_per_s"] = up.rows / out["backfill_update_s"]
    out["backfill_fh_mean"] = float(np.mean(ages)) * FH_PER_FLIGHT
    daily: list[dict[str, float]] = []
    for d in range(days):
        files = [
            _write(rec.filter(pa.array(flight == a + d + 1)), inbox / f"{u.unit_id}-{a + d + 1:05d}.parquet")
            for u, a, (rec, flight) in zip(fleet, ages, tables, strict=True)
        ]  # fmt: skip
        t0 = time.perf_counter()
        rep = pcm_phm.fleet_ingest(store, files)
        t_ing = time.perf_counter() - t0
        assert len(rep.accepted) == n, rep.rejected[:2]
        if d in (0, days - 1):  # early and late: a fresh process, its peak memory
            m = _measured_update(store, args.workers)
            daily.append({"day": d, "ingest_s": t_ing, "update_s": m["s"],
                          "advanced": m["elements"], "held": m["held"],
                          "rss_mb": m["rss_mb"], "worker_rss_mb": m["worker_rss_mb"]})  # fmt: skip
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
    # the worst day: two weeks of every unit's flights at once, every monitor closes a block
    files = [
        _write(rec.filter(pa.array(flight > a + days)), inbox / f"{u.unit_id}-late.parquet")
        for u, a, (rec, flight) in zip(fleet, ages, tables, strict=True)
    ]
    pcm_phm.fleet_ingest(store, files)
    t0 = time.perf_counter()
    r = pcm_phm.fleet_update(store, workers=args.workers)
    out["worst_day_update_s"] = time.perf_counter() - t0
    out["worst_day_advanced"] = r.elements
    out["worst_unit_updates_per_s"] = r.elements / out["worst_day_update_s"]
    size, count = _folder_bytes(store)
    out["store_mb"] = size / 1e6
    out["store_files"] = count
    out["sqlite_mb"] = (store / "station.sqlite").stat().st_size / 1e6
    flown_days = float(np.mean(ages)) + days + WORST_DAYS
    out["store_kb_per_unit_day"] = size / 1e3 / n / flown_days
    decisions = pcm_phm.fleet_status(store).to_pandas()["decision"].value_counts()
    out["decisions"] = {str(k): int(v) for k, v in decisions.items()}
    return out


def _print(res: dict[str, Any]) -> None:
    n = res["units"]
    first, last = res["daily"][0], res["daily"][-1]
    print(f"\n=== {n} helicopters, {res['days']} days (+ backfill of {res['backfill_fh_mean']:.0f} "
          f"fh a unit on average, + a fortnight at once) ===")  # fmt: skip
    print(f"backfill: ingest {res['backfill_ingest_s']:.1f} s, update {res['backfill_update_s']:.1f} s "
          f"({res['backfill_rows']} rows, {res['backfill_rows_per_s']:.0f} rows/s)")  # fmt: skip
    print(f"daily ingest ({n} files): {res['daily_ingest_s_mean']:.2f} s "
          f"({res['daily_ingest_s_mean'] / n * 1e3:.1f} ms a file)")  # fmt: skip
    print(f"daily update of the fleet: {res['daily_update_s_mean']:.2f} s mean, "
          f"{res['daily_update_s_max']:.2f} s max ({res['unit_updates_per_s']:.0f} unit-updates/s; "
          f"{res['advanced_per_day']:.0f} monitors advanced a day, the others held back)")  # fmt: skip
    print(f"worst day (every monitor closes a block): {res['worst_day_update_s']:.1f} s for "
          f"{res['worst_day_advanced']} monitors ({res['worst_unit_updates_per_s']:.0f}/s)")
    print(f"fresh-process daily update: day {first['day']}: {first['update_s']:.1f} s, peak RSS "
          f"{first['rss_mb']:.0f} MB (+ workers {first['worker_rss_mb']:.0f} MB); day "
          f"{last['day']}: {last['update_s']:.1f} s, {last['rss_mb']:.0f} MB (+ "
          f"{last['worker_rss_mb']:.0f} MB)")  # fmt: skip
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
    ap.add_argument("--days", default="40,8", help="flying days simulated per fleet size")
    ap.add_argument("--workers", type=int, default=2, help="update worker processes")
    ap.add_argument("--particles", type=int, default=500, help="particles a filter")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None, metavar="FILE", help="all figures as JSON")
    ap.add_argument("--keep", default=None, metavar="DIR", help="keep the stores in DIR")
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    days = [int(x) for x in args.days.split(",")]
    days += [days[-1]] * (len(sizes) - len(days))
    root = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="fleet-station-"))
    root.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    try:
        training = synthetic_test_records(args.seed, histories=30, healthy_histories=0,
                                          step_fh=25.0, eol_range_fh=LIVES)  # fmt: skip
        write_database(root / "test-db", training, "testing", seed=args.seed)
        print(f"{os.cpu_count()} CPUs, {args.workers} update workers, {args.particles} particles")
        results = []
        for n, d in zip(sizes, days, strict=True):
            results.append(run_size(n, d, root, args))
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
