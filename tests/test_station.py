"""The fleet ground station (pcm_phm.station): incremental updates equal one run over every
record, to the last digit; bounded state; ingest's refusals; replacements; the plan; the CLI."""

from __future__ import annotations

import contextlib
import json
import pickle
import sqlite3
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

import pcm_phm
from pcm_phm.cli import main
from pcm_phm.errors import InputError
from pcm_phm.features.synthetic import synthetic_test_records, write_database
from pcm_phm.records.monitor import AssessConfig, Monitor
from pcm_phm.station.engine import StateCodec, element_seed, new_monitor
from pcm_phm.station.fleetsim import flight_files, simulated_fleet, unit_records
from pcm_phm.station.ingest import stored_records
from pcm_phm.station.records import aggregate, sample_columns
from pcm_phm.station.store import Store

LIVES = (800.0, 1600.0)
N_FLIGHTS = 520  # 1040 fh: every unit alarms, the shortest lives reach their end
PARTICLES = 100


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("station")
    training = synthetic_test_records(3, histories=10, healthy_histories=2, step_fh=25.0,
                                      eol_range_fh=LIVES)  # fmt: skip
    write_database(root / "test-db", training, "testing", seed=3)
    fleet = simulated_fleet(3, 11, eol_range_fh=LIVES)
    records = {u.unit_id: unit_records(u, N_FLIGHTS, 11) for u in fleet}
    rng = np.random.default_rng(5)
    files: list[Path] = []
    for unit, rec in records.items():
        sizes = [int(s) for s in rng.choice([1, 1, 2, 5, 20, 40], size=200)]
        files += flight_files(rec, root / "inbox" / unit, sizes)
    first = {p: float(pd.read_parquet(p, columns=["time_fh"])["time_fh"].iloc[0]) for p in files}
    files.sort(key=lambda p: (first[p], p.name))  # in order of arrival: by first flight
    return {"root": root, "fleet": fleet, "records": records, "files": files}


def _init(path: Path, world: dict[str, Any], **kw: Any) -> pcm_phm.api.StationInfo:
    units = [u.unit_id for u in world["fleet"]]
    return pcm_phm.fleet_init(path, 70.0, dp_unit="psid", test_db=world["root"] / "test-db",
                              units=units, particles=PARTICLES, **kw)  # fmt: skip


def dump(store: Path) -> dict[str, pd.DataFrame]:
    """Every table that holds results, in a canonical order (no timestamps, no versions)."""
    out = {}
    with contextlib.closing(sqlite3.connect(store / "station.sqlite")) as conn:
        for table, key in (("rows", "unit_id, element, time_fh"), ("blocks", "unit_id, element, time_fh"),
                           ("statuses", "unit_id"), ("flights", "unit_id, flight_id"),
                           ("elements", "unit_id, element")):  # fmt: skip
            df = pd.read_sql_query(f"SELECT * FROM {table} ORDER BY {key}", conn)
            out[table] = df.drop(columns=["updated_at", "logged_at"], errors="ignore")
        states = pd.read_sql_query("SELECT * FROM states ORDER BY unit_id, element", conn)
        out["states"] = states.drop(columns=["version", "blob"])
    return out


def monitors(store: Path) -> dict[tuple[str, int], Monitor]:
    """Every saved monitor of a store, loaded."""
    s = Store(store)
    codec = StateCodec(s.prior)
    with contextlib.closing(s.connect()) as conn:
        rows = conn.execute("SELECT unit_id, element, blob FROM states WHERE blob IS NOT NULL")
        return {(u, int(e)): codec.loads(b) for u, e, b in rows.fetchall()}


def assert_same_monitor(a: Monitor, b: Monitor) -> None:
    """Two monitors in the same state: their filters, posteriors, detectors and open blocks,
    and the rows they give for the same next samples."""
    assert a._pf is not None and b._pf is not None and a._similarity is not None
    assert b._similarity is not None and a._blocks is not None and b._blocks is not None
    np.testing.assert_array_equal(a._pf.particles, b._pf.particles)
    np.testing.assert_array_equal(a._pf.log_weights, b._pf.log_weights)
    np.testing.assert_array_equal(a._pf.rng.state, b._pf.rng.state)
    np.testing.assert_array_equal(a._similarity.log_weights, b._similarity.log_weights)
    assert a._blocks._values == b._blocks._values and a._last_time == b._last_time
    t = a._last_time + np.arange(1.0, 101.0)
    z = np.full(t.size, 3.0e5)
    pd.testing.assert_frame_equal(a.update(t, z), b.update(t, z), check_exact=True)


@pytest.fixture(scope="module")
def stores(world: dict[str, Any], tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Store ``daily``: each file ingested then an update; ``batch``: all files, one update."""
    base = tmp_path_factory.mktemp("stores")
    daily, batch = base / "daily", base / "batch"
    _init(daily, world)
    _init(batch, world)
    blob_sizes: list[tuple[float, int]] = []
    held = 0
    for f in world["files"]:
        assert not pcm_phm.fleet_ingest(daily, [f]).rejected
        held += pcm_phm.fleet_update(daily).held
        with contextlib.closing(sqlite3.connect(daily / "station.sqlite")) as conn:
            row = conn.execute(
                "SELECT fed_until_fh, length(blob) FROM states WHERE unit_id = 'H0001'"
            ).fetchone()
        if row is not None and row[1] is not None:
            blob_sizes.append((float(row[0]), int(row[1])))
    rep = pcm_phm.fleet_ingest(batch, world["files"])
    assert len(rep.accepted) == len(world["files"]) and not rep.rejected
    pcm_phm.fleet_update(batch)
    return {"daily": daily, "batch": batch, "blob_sizes": blob_sizes, "held": held}


def test_daily_updates_equal_one_run_over_all_records_to_the_last_digit(
    stores: dict[str, Any], world: dict[str, Any]
) -> None:
    assert stores["held"] > 20  # updates that held samples back (no block closed)
    daily, batch = dump(stores["daily"]), dump(stores["batch"])
    for table in ("rows", "blocks", "statuses", "flights", "elements"):
        pd.testing.assert_frame_equal(daily[table], batch[table], check_exact=True, obj=table)
    # the daily store held back the samples after its last block: fed, the states are equal
    assert pcm_phm.fleet_update(stores["daily"], flush=True).rows == 0
    pd.testing.assert_frame_equal(dump(stores["daily"])["states"], batch["states"],
                                  check_exact=True)  # fmt: skip
    saved_daily, saved_batch = monitors(stores["daily"]), monitors(stores["batch"])
    assert sorted(saved_daily) == sorted(saved_batch) and len(saved_daily) == 3
    for key, mon in saved_daily.items():
        assert_same_monitor(mon, saved_batch[key])
    rows = daily["rows"]
    assert len(rows) > 3 * 30 and rows["alarm"].astype(bool).any()
    # and both equal the Monitor itself fed every record of the unit in one call
    store = Store(stores["daily"])
    for unit in world["records"]:
        s = aggregate(
            {c: stored_records(store, unit)[c].to_numpy() for c in sample_columns(store.config)}
        )
        mon = new_monitor(store.config, store.prior, unit, 0)
        direct = mon.update(s["station_time_fh"], s["station_dp_pa"])
        mine = rows[rows["unit_id"] == unit]
        np.testing.assert_array_equal(mine["time_fh"].to_numpy(), direct["time"].to_numpy())
        for a, b in (("rul_median_fh", "rul_median"), ("rul_p05_fh", "rul_p05"),
                     ("confidence", "confidence")):  # fmt: skip
            np.testing.assert_array_equal(
                pd.to_numeric(mine[a]).to_numpy(dtype=float), direct[b].to_numpy(dtype=float)
            )
        status = daily["statuses"].set_index("unit_id").loc[unit]
        assert status["rul_median_fh"] == direct["rul_median"].iloc[-1]
        assert status["replace_before_fh"] == direct["time"].iloc[-1] + direct["rul_p05"].iloc[-1]


def test_a_rebuild_replays_every_element_to_the_same_state(stores: dict[str, Any]) -> None:
    pcm_phm.fleet_update(stores["daily"], flush=True)
    before = dump(stores["daily"])
    rep = pcm_phm.fleet_update(stores["daily"], rebuild=True)
    assert rep.elements == 3 and rep.stale == 0
    after = dump(stores["daily"])
    for table in before:
        pd.testing.assert_frame_equal(before[table], after[table], check_exact=True, obj=table)
    assert pcm_phm.fleet_update(stores["daily"]).elements == 0  # nothing new: nothing to do


def test_the_state_is_bounded_whatever_the_length_of_the_history(stores: dict[str, Any]) -> None:
    sizes = np.array([s for t, s in stores["blob_sizes"] if t > 300.0])  # past the baseline
    assert sizes.size > 20
    assert sizes.max() < 1.05 * np.median(sizes), sizes  # 700 fh later, the same size
    with contextlib.closing(sqlite3.connect(stores["daily"] / "station.sqlite")) as conn:
        n_rows = conn.execute("SELECT COUNT(*) FROM rows WHERE unit_id = 'H0001'").fetchone()[0]
    assert n_rows > 35  # while the stored trend grew


def test_forget_history_changes_no_row_and_bounds_the_monitor() -> None:
    t = np.arange(0.0, 3000.0, 0.1)
    rng = np.random.default_rng(3)
    dp = 2e4 * np.exp(t / 900.0) * (1.0 + 0.02 * rng.standard_normal(t.size))
    cfg = AssessConfig(n_particles=100, baseline_span=200.0, block_dt=5.0)
    kept, trimmed = Monitor(1e6, config=cfg), Monitor(1e6, config=cfg)
    a, b, sizes = [], [], []
    for lo in range(0, t.size, 777):
        sl = slice(lo, lo + 777)
        a.append(kept.update(t[sl], dp[sl]))
        b.append(trimmed.update(t[sl], dp[sl]))
        trimmed.forget_history(0)
        sizes.append(len(pickle.dumps(trimmed)))
    pd.testing.assert_frame_equal(pd.concat(a, ignore_index=True), pd.concat(b, ignore_index=True),
                                  check_exact=True)  # fmt: skip
    assert kept.rows.shape[0] > 250 and trimmed.rows.shape[0] == 0
    later = sizes[2:]  # past the baseline: bounded (the open block's <= 50 samples vary it)
    assert max(later) - min(later) < 50 * 10 and len(pickle.dumps(kept)) > 2 * max(later)
    with pytest.raises(InputError, match="keep"):
        trimmed.forget_history(-1)


def test_element_streams_differ_and_repeat() -> None:
    seeds = {element_seed(0, u, e) for u in ("A", "B") for e in (0, 1)}
    assert len(seeds) == 4 and element_seed(0, "A", 0) == element_seed(0, "A", 0)


# ------------------------------------------------------------------------------------ ingest
def _one_flight(world: dict[str, Any], unit: str, k: int) -> pd.DataFrame:
    rec = world["records"][unit]
    return rec[rec["flight_id"] == f"{unit}-{k:05d}"].reset_index(drop=True)


def test_ingest_refuses_bad_files_moves_them_aside_and_takes_the_others(
    world: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    store = tmp_path / "st"
    _init(store, world)
    inbox = tmp_path / "in"
    inbox.mkdir()
    good = inbox / "good.parquet"
    pd.concat([_one_flight(world, "H0001", k) for k in (1, 2, 3)]).to_parquet(good)
    again_same = inbox / "same-flight.csv"  # flight 3 again, stored with the same data
    _one_flight(world, "H0001", 3).to_csv(again_same, index=False)
    nan = _one_flight(world, "H0001", 4)
    nan.loc[1, "dp_hp_filter_pa"] = np.nan
    bad = {"nan": nan}
    bad["columns"] = _one_flight(world, "H0001", 4).drop(columns=["dp_hp_filter_pa"])
    back = pd.concat([_one_flight(world, "H0001", k) for k in (5, 4)])
    bad["backwards"] = back
    bad["stranger"] = _one_flight(world, "H0001", 4).assign(unit_id="ZZ9")
    other = _one_flight(world, "H0001", 2)
    other["dp_hp_filter_pa"] *= 1.01
    bad["other-data"] = other
    bad["before-stored"] = _one_flight(world, "H0002", 1).assign(unit_id="H0001",
                                                                 flight_id="H0001-00000")  # fmt: skip
    paths = [good]
    for name, df in bad.items():
        paths.append(inbox / f"{name}.parquet")
        df.to_parquet(paths[-1])
    later = inbox / "later.parquet"
    _one_flight(world, "H0001", 4).to_parquet(later)
    argv = ["fleet", "ingest", "--store", str(store), *map(str, paths), str(again_same), str(later)]
    assert main(argv) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == len(bad) and all(
        line.startswith("pcm-phm fleet ingest: error: FILE=") for line in lines
    )
    reasons = dict(zip(bad, lines, strict=True))
    assert "row 1" in reasons["nan"] and "dp_hp_filter_pa" in reasons["nan"]
    assert "missing column(s) dp_hp_filter_pa" in reasons["columns"]
    assert "do not go backwards" in reasons["backwards"]
    assert "'ZZ9' was never registered" in reasons["stranger"]
    assert "already stored with other data" in reasons["other-data"]
    assert "before its last stored sample" in reasons["before-stored"]
    assert "ingested good.parquet: 3 flight(s)" in out and "ingested later.parquet" in out
    assert "already stored same-flight.csv: nothing new" in out
    for name in bad:  # moved aside with their reasons, the good ones left where they were
        assert not (inbox / f"{name}.parquet").exists()
        assert (store / "rejected" / f"{name}.parquet").exists()
        assert (store / "rejected" / f"{name}.parquet.reason.txt").read_text().strip()
    assert good.exists() and later.exists()
    with contextlib.closing(sqlite3.connect(store / "station.sqlite")) as conn:
        flights = [f for (f,) in conn.execute("SELECT flight_id FROM flights ORDER BY t_first")]
    assert flights == [f"H0001-{k:05d}" for k in (1, 2, 3, 4)]
    rep = pcm_phm.fleet_ingest(store, [good, later])  # re-ingest: nothing added
    assert rep.duplicates == ["good.parquet", "later.parquet"] and not rep.accepted
    rep = pcm_phm.fleet_ingest(store, [tmp_path / "missing.parquet"])
    assert rep.rejected[0]["reason"] == "an existing CSV or Parquet file"


def test_a_unit_never_registered_is_refused_until_it_is(
    world: dict[str, Any], tmp_path: Path
) -> None:
    store = tmp_path / "st"
    pcm_phm.fleet_init(store, 70.0, dp_unit="psid", test_db=world["root"] / "test-db")
    f = tmp_path / "f.parquet"
    _one_flight(world, "H0002", 1).to_parquet(f)
    rep = pcm_phm.fleet_ingest(store, [f])
    assert "never registered" in rep.rejected[0]["reason"] and not f.exists()
    assert pcm_phm.fleet_register(store, ["H0002", "H0002"]) == {
        "registered": ["H0002"],
        "known": [],
    }
    assert pcm_phm.fleet_register(store, ["H0002"])["known"] == ["H0002"]
    moved = Path(rep.rejected[0]["moved_to"])
    assert pcm_phm.fleet_ingest(store, [moved]).accepted[0]["units"] == ["H0002"]
    with pytest.raises(InputError, match="store"):
        pcm_phm.fleet_init(store, 70.0, dp_unit="psid", test_db=world["root"] / "test-db")
    with pytest.raises(InputError, match="store"):
        pcm_phm.fleet_status(tmp_path / "nowhere")


# ------------------------------------------------------------------------------- replacement
def test_a_replacement_starts_a_new_element_even_when_logged_late(
    world: dict[str, Any], tmp_path: Path
) -> None:
    unit, at = "H0003", 601.0  # between flight 300 (600 fh) and 301 (602 fh)
    files = flight_files(world["records"][unit], tmp_path / "in", 40)
    on_time, late = tmp_path / "on-time", tmp_path / "late"
    for store in (on_time, late):
        _init(store, world)
    pcm_phm.fleet_replace(on_time, unit, at)  # logged before the records after it come in
    pcm_phm.fleet_ingest(on_time, files)
    pcm_phm.fleet_update(on_time)
    pcm_phm.fleet_ingest(late, files)
    pcm_phm.fleet_update(late)  # element 0 read past the replacement...
    pcm_phm.fleet_replace(late, unit, at, note="logged a week late")
    assert pcm_phm.fleet_status(late).table.set_index("unit_id").loc[unit, "decision"] == "no_data"
    pcm_phm.fleet_update(late)  # ...and is replayed up to it
    a, b = dump(on_time), dump(late)
    for table in ("rows", "blocks", "statuses", "states"):
        pd.testing.assert_frame_equal(a[table], b[table], check_exact=True, obj=table)
    rows = a["rows"][a["rows"]["unit_id"] == unit]
    assert rows.loc[rows["element"] == 0, "time_fh"].max() < at
    assert rows.loc[rows["element"] == 1, "time_fh"].min() > at
    status = a["statuses"].set_index("unit_id").loc[unit]
    assert status["element"] == 1 and status["installed_at_fh"] == at
    # the new element's monitor is a fresh one on the records from the replacement on
    store = Store(on_time)
    rec = stored_records(store, unit)
    rec = rec[rec["station_time_fh"] >= at]
    s = aggregate({c: rec[c].to_numpy() for c in sample_columns(store.config)})
    direct = new_monitor(store.config, store.prior, unit, 1).update(
        s["station_time_fh"], s["station_dp_pa"]
    )
    np.testing.assert_array_equal(rows.loc[rows["element"] == 1, "time_fh"], direct["time"])
    with pytest.raises(InputError, match="after the current element"):
        pcm_phm.fleet_replace(on_time, unit, 500.0)
    with pytest.raises(InputError, match="registered unit"):
        pcm_phm.fleet_replace(on_time, "nobody", 900.0)


# ------------------------------------------------------------------------------------- plan
def test_the_plan_lists_the_filters_due_before_the_inspection_with_their_risk(
    stores: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    status = pcm_phm.fleet_status(stores["batch"]).to_pandas().set_index("unit_id")
    assert set(status["decision"]) <= {"replace_now", "replace_at_inspection", "monitor"}
    now = float(status["data_until_fh"].max())
    plans = {
        t: pcm_phm.fleet_plan(stores["batch"], t).to_pandas() for t in (now, now + 150, now + 2000)
    }
    assert len(plans[now]) <= len(plans[now + 150]) <= len(plans[now + 2000]) == 3
    due = set(status.index[status["replace_before_fh"] < now + 150])
    assert set(plans[now + 150]["unit_id"]) >= due
    far = plans[now + 2000].set_index("unit_id")["risk_before_inspection"]
    near = plans[now + 150].set_index("unit_id")["risk_before_inspection"]
    assert (far.between(0.0, 1.0)).all() and all(near[u] <= far[u] for u in near.index)
    rc = main(["fleet", "plan", "--store", str(stores["batch"]), "--next-inspection", str(now + 150),
               "--json", "-"])  # fmt: skip
    out, err = capsys.readouterr()
    payload = json.loads(out)
    assert rc == 0 and [r["unit_id"] for r in payload["replace"]] == list(
        plans[now + 150]["unit_id"]
    )
    assert "filter(s) to replace" in err and payload["units"] == 3
    per_unit = {u: now + 150 for u in status.index} | {"H0001": now}
    by_unit = pcm_phm.fleet_plan(stores["batch"], per_unit).to_pandas()
    assert set(by_unit["unit_id"]) <= set(plans[now + 150]["unit_id"])


def test_cli_fleet_conventions(stores: dict[str, Any], tmp_path: Path,
                               capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    assert main(["fleet"]) == 0 and "example" in capsys.readouterr().out
    st = str(stores["batch"])
    assert main(["fleet", "replace", "--store", st, "nobody", "--at", "5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pcm-phm fleet: error: UNIT='nobody'") and len(err.splitlines()) == 1
    assert main(["fleet", "status", "--store", st, "--json", "-"]) == 0
    out = capsys.readouterr().out
    assert len(json.loads(out)["units"]) == 3
    page = tmp_path / "p.html"
    assert main(["fleet", "dashboard", "--store", st, "--out", str(page)]) == 0
    assert main(["fleet", "dashboard", "--store", st, "--out", str(page)]) == 2
    assert "--out=" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse: one or the other
        main(["fleet", "update", "--store", st, "--workers", "1", "--scheduler", "tcp://h:1"])
    assert main(["fleet", "init", "--store", str(tmp_path / "x"), "--failure-dp", "70",
                 "--dp-unit", "psid"]) == 2  # fmt: skip
    assert (
        "--train=" in capsys.readouterr().err and not (tmp_path / "x" / "station.sqlite").exists()
    )
