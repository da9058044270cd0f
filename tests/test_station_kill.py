"""SIGKILL at random points of ``pcm-phm fleet ingest`` and ``fleet update`` (real subprocesses):
nothing acknowledged is lost, and rerunning ends in the state of an uninterrupted run."""

from __future__ import annotations

import contextlib
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

import pcm_phm
from pcm_phm.features.synthetic import synthetic_test_records, write_database
from pcm_phm.station.fleetsim import flight_files, simulated_fleet, unit_records

KILLS = 3
SRC = str(Path(pcm_phm.__file__).resolve().parents[1])


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "pcm_phm.cli", "fleet", *args]


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}


def _dump(store: Path) -> dict[str, pd.DataFrame]:
    out = {}
    with contextlib.closing(sqlite3.connect(store / "station.sqlite")) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        for table, key, drop in (
            ("files", "name", ["ingested_at"]), ("parts", "part_id", []),
            ("flights", "unit_id, flight_id", []), ("units", "unit_id", ["registered_at"]),
            ("rows", "unit_id, element, time_fh", []), ("blocks", "unit_id, element, time_fh", []),
            ("statuses", "unit_id", ["updated_at"]), ("states", "unit_id, element", ["blob"]),
        ):  # fmt: skip
            df = pd.read_sql_query(f"SELECT * FROM {table} ORDER BY {key}", conn)
            out[table] = df.drop(columns=drop)
    return out


def _assert_same(a: dict[str, pd.DataFrame], b: dict[str, pd.DataFrame]) -> None:
    for table in a:
        pd.testing.assert_frame_equal(a[table], b[table], check_exact=True, obj=table)


def _timed(argv: list[str], marker: str) -> tuple[float, float]:
    """Run ``argv`` to its end; the times [s] of its first and last line starting with
    ``marker`` (stdout or stderr): the span in which it commits."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)  # fmt: skip
    assert proc.stdout is not None
    stamps = [time.perf_counter() - t0 for line in proc.stdout if line.startswith(marker)]
    assert proc.wait() == 0 and len(stamps) >= 2
    return stamps[0], stamps[-1]


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("kill")
    training = synthetic_test_records(4, histories=8, healthy_histories=0, step_fh=25.0,
                                      eol_range_fh=(600.0, 1000.0))  # fmt: skip
    write_database(root / "test-db", training, "testing", seed=4)
    fleet = simulated_fleet(10, 21, eol_range_fh=(600.0, 1000.0))
    records = {u.unit_id: unit_records(u, 250, 21) for u in fleet}
    daily: list[Path] = []  # the ingest test's: 12 flights a file, 3 units
    for unit in list(records)[:3]:
        daily += flight_files(records[unit], root / "daily", 12)
    daily.sort(key=lambda p: (p.stem.split("-")[1], p.stem))  # by flight, then unit
    backlog = [flight_files(rec, root / "backlog", 250)[0] for rec in records.values()]
    units = list(records)

    def init(path: Path) -> None:
        pcm_phm.fleet_init(path, 70.0, dp_unit="psid", test_db=root / "test-db", units=units,
                           particles=1000)  # fmt: skip

    ingested, updated = root / "ingested", root / "updated"  # uninterrupted runs, timed
    init(ingested)
    span_ingest = _timed(_cli("ingest", "--store", str(ingested), *map(str, daily)), "ingested ")
    pcm_phm.fleet_update(ingested)
    init(updated)
    pcm_phm.fleet_ingest(updated, backlog)
    span_update = _timed(_cli("update", "--store", str(updated), "--chunk-size", "1"), "committed ")
    return {"root": root, "daily": daily, "backlog": backlog, "init": init,
            "ingested": _dump(ingested), "updated": _dump(updated),
            "span_ingest": span_ingest, "span_update": span_update}  # fmt: skip


def _count(marker: str) -> Any:
    """Items a progress line reports: 1 a line ``ingested ...``, N for ``committed N ...``."""

    def count(line: str) -> int:
        if not line.startswith(marker):
            return 0
        word = line.split()[1]
        return int(word) if word.isdigit() else 1

    return count


def _kill_during(argv: list[str], marker: str, after: int, delay: float) -> tuple[int, list[str]]:
    """Run ``argv``; SIGKILL it ``delay`` [s] after its progress lines starting with ``marker``
    have reported ``after`` items (a random point inside its work, not in its start-up);
    returns its exit code and every line it wrote."""
    proc = subprocess.Popen(argv, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)  # fmt: skip
    assert proc.stdout is not None
    lines, seen, count = [], 0, _count(marker)
    for line in proc.stdout:
        lines.append(line)
        seen += count(line)
        if seen >= after:
            time.sleep(delay)
            proc.send_signal(signal.SIGKILL)
            break
    lines += proc.stdout.readlines()
    return proc.wait(timeout=60), lines


def test_ingest_killed_at_random_points_loses_nothing_acknowledged(
    world: dict[str, Any], tmp_path: Path
) -> None:
    store = tmp_path / "st"
    world["init"](store)
    rng = np.random.default_rng(2026)
    files = world["daily"]
    argv = _cli("ingest", "--store", str(store), *map(str, files))
    landed = 0
    first, last = world["span_ingest"]
    gap = (last - first) / len(files)
    for _ in range(KILLS):  # after a random number of files, at a random point of the next
        with contextlib.closing(sqlite3.connect(store / "station.sqlite")) as conn:
            before = {n for (n,) in conn.execute("SELECT name FROM files")}
        left = len(files) - len(before)
        rc, out = _kill_during(argv, "ingested ", int(rng.integers(1, max(2, left // 2))),
                               rng.uniform(0.0, 1.5 * gap))  # fmt: skip
        acknowledged = {line.split()[1].rstrip(":") for line in out
                        if line.startswith("ingested ")}  # fmt: skip
        with contextlib.closing(sqlite3.connect(store / "station.sqlite")) as conn:
            stored = {n for (n,) in conn.execute("SELECT name FROM files")}
        assert acknowledged <= stored  # what was said to be in is in
        assert rc == -signal.SIGKILL or stored == {p.name for p in files}
        landed += rc == -signal.SIGKILL and before < stored < {p.name for p in files}
    assert landed >= 2, "the kills did not land in the middle of the ingest"
    done = subprocess.run(argv, env=_env(), capture_output=True, text=True, check=True)
    assert "0 refused" in done.stdout
    pcm_phm.fleet_update(store)
    _assert_same(_dump(store), world["ingested"])


def test_update_killed_at_random_points_ends_as_an_uninterrupted_run(
    world: dict[str, Any], tmp_path: Path
) -> None:
    store = tmp_path / "st"
    world["init"](store)
    assert not pcm_phm.fleet_ingest(store, world["backlog"]).rejected
    rng = np.random.default_rng(7)
    argv = _cli("update", "--store", str(store), "--chunk-size", "1")  # a commit a unit
    landed = 0
    first, last = world["span_update"]
    gap = (last - first) / len(world["backlog"])
    history: list[tuple[int, int, int]] = []
    for _ in range(KILLS):  # after a random number of commits, at a random point of the next
        with contextlib.closing(sqlite3.connect(store / "station.sqlite")) as conn:
            left = len(world["backlog"]) - conn.execute("SELECT COUNT(*) FROM states").fetchone()[0]
        if left < 3:
            break
        target = int(rng.integers(1, max(2, left // 2)))
        rc, _ = _kill_during(argv, "committed ", target, rng.uniform(0.0, 0.5 * gap))
        with contextlib.closing(sqlite3.connect(store / "station.sqlite")) as conn:
            done = conn.execute("SELECT COUNT(*) FROM states").fetchone()[0]
            orphan = conn.execute(
                "SELECT COUNT(*) FROM rows r WHERE NOT EXISTS (SELECT 1 FROM states s "
                "WHERE s.unit_id = r.unit_id AND s.element = r.element)"
            ).fetchone()[0]
        assert orphan == 0  # a unit's rows commit with its state, or neither does
        landed += rc == -signal.SIGKILL and 0 < done < len(world["backlog"])
        history.append((rc, target, done))
    assert landed >= 2, f"the kills did not land between two units' commits: {history}"
    subprocess.run(argv, env=_env(), capture_output=True, check=True)
    _assert_same(_dump(store), world["updated"])
