"""``fleet update`` on a local process pool and on a real ``dask scheduler`` / ``dask worker``
pair gives the in-process result, to the last digit."""

from __future__ import annotations

import contextlib
import shutil
import sqlite3
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

import pcm_phm
from pcm_phm.features.synthetic import synthetic_test_records, write_database
from pcm_phm.station.fleetsim import flight_files, simulated_fleet, unit_records

SRC = str(Path(pcm_phm.__file__).resolve().parents[1])


def _dump(store: Path) -> dict[str, pd.DataFrame]:
    with contextlib.closing(sqlite3.connect(store / "station.sqlite")) as conn:
        return {
            t: pd.read_sql_query(f"SELECT * FROM {t} ORDER BY unit_id, element{k}", conn).drop(
                columns=["updated_at", "blob"], errors="ignore"
            )
            for t, k in (
                ("rows", ", time_fh"),
                ("blocks", ", time_fh"),
                ("statuses", ""),
                ("states", ""),
            )  # fmt: skip
        }


@pytest.fixture(scope="module")
def ingested(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("dask-store")
    training = synthetic_test_records(6, histories=8, healthy_histories=0, step_fh=25.0,
                                      eol_range_fh=(600.0, 1000.0))  # fmt: skip
    write_database(root / "test-db", training, "testing", seed=6)
    fleet = simulated_fleet(5, 31, eol_range_fh=(600.0, 1000.0))
    files = [f for u in fleet for f in flight_files(unit_records(u, 300, 31), root / "in", 100)]
    store = root / "store"
    pcm_phm.fleet_init(store, 70.0, dp_unit="psid", test_db=root / "test-db",
                       units=[u.unit_id for u in fleet], particles=200)  # fmt: skip
    assert len(pcm_phm.fleet_ingest(store, files).accepted) == len(files)
    return store


def _run(ingested: Path, target: Path, **kw: Any) -> dict[str, pd.DataFrame]:
    shutil.copytree(ingested, target)
    rep = pcm_phm.fleet_update(target, **kw)
    assert rep.elements == 5 and rep.stale == 0 and rep.rows > 5 * 10
    return _dump(target)


def test_pool_and_dask_updates_equal_the_in_process_one(
    ingested: Path, dask_cluster: str, tmp_path: Path
) -> None:
    here = _run(ingested, tmp_path / "in-process")
    pool = _run(ingested, tmp_path / "pool", workers=2, chunk_size=1)
    remote = _run(ingested, tmp_path / "dask", scheduler=dask_cluster)
    for table in here:
        pd.testing.assert_frame_equal(pool[table], here[table], check_exact=True, obj=table)
        pd.testing.assert_frame_equal(remote[table], here[table], check_exact=True, obj=table)
    assert here["statuses"]["alarm"].astype(bool).any()
