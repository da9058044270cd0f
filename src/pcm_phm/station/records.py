"""Per-flight record files as the station reads them: two formats, one monitored sample stream.

A record file (CSV or Parquet) holds the rows of one or several flights of one or several units,
with a ``unit_id`` and a ``flight_id`` column, in one of two formats:

- **testing**: the testing database's record columns (``time_fh`` [fh], ``dp_hp_filter_pa``
  [Pa], ``q_orifice_m3s`` [m^3/s], ``t_oil_c`` [degC], ...; ``history_id`` stands for a
  missing ``unit_id``). With ``dp_reference = "rated"`` the filter dP is referred to rated flow
  and 40 degC by the laminar law, dP_ref = dP · μ_th(40 °C)/μ_th(T) · Q_rated/Q: the raw dP of
  a ground run swings tenfold with the oil temperature (-40 to 49 degC cold starts), the referred
  one follows the clogging, and reaches 70 psid where the unit's own end of life is (the
  indicator setting defines φ_crit at rated flow and 40 degC). ``"raw"`` takes it as it is.
- **recording**: the recording columns ``assess`` reads, named by the store's settings (a time
  column in ``time_unit``, converted to hours, ``dp`` or ``p_up``/``p_down`` in ``dp_unit``,
  optional flow and temperature).

The station's time is the unit's flight hours; rows of a unit that share a time (the windows of
one snapshot, a ground run and an in-flight snapshot logged together) are one sample, their mean.
Every problem raises :class:`~pcm_phm.errors.InputError` with field ``file`` and says what is
wrong: missing columns (with the available ones), NaNs (column and row), times going backwards,
flights that overlap in time.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
from numpy.typing import NDArray

from pcm_phm.errors import InputError
from pcm_phm.physics.fluid import theoretical_viscosity_pa_s
from pcm_phm.records.checks import time_unit_factor
from pcm_phm.records.readers import RecordedRun, dp_to_pa
from pcm_phm.station.config import REFERENCE_TEMPERATURE_C, StationConfig

FloatArray = NDArray[np.float64]

TESTING_COLUMNS = ("time_fh", "dp_hp_filter_pa")
"""A file holding these columns is in the testing-database format."""
SAMPLE_COLUMNS = ("station_time_fh", "station_dp_pa", "station_flow", "station_temperature_c")
"""Columns the station adds to each stored row: the monitored sample of the row (flow and
temperature only for a recording-format store that names them)."""


@dataclass(frozen=True)
class Flight:
    """One flight of a unit in a file: its first and last sample time [fh], samples, digest."""

    flight_id: str
    t_first: float
    t_last: float
    n_samples: int
    digest: str


@dataclass(frozen=True)
class UnitRecords:
    """The rows of one unit in one file (an Arrow table), with the station's sample columns."""

    unit_id: str
    rows: pa.Table
    flights: tuple[Flight, ...]

    @property
    def t_first(self) -> float:
        return self.flights[0].t_first

    @property
    def t_last(self) -> float:
        return self.flights[-1].t_last


def read_table(path: Path) -> pa.Table:
    """A CSV or Parquet file as an Arrow table (ids read as text), or :class:`InputError`."""
    if not path.is_file():
        raise InputError("file", str(path), "an existing CSV or Parquet file")
    suffix = path.suffix.lower()
    try:
        if suffix in (".parquet", ".pq"):
            return pq.read_table(path)
        if suffix in (".csv", ".txt", ".gz"):
            text = {"unit_id": pa.string(), "flight_id": pa.string()}
            return pacsv.read_csv(path, convert_options=pacsv.ConvertOptions(column_types=text))
    except Exception as exc:  # pyarrow raises its own types for corrupt files
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError("file", path.name, f"a readable CSV or Parquet file ({reason})") from None
    raise InputError("file", path.name, "a file ending in .csv or .parquet")


def file_format(table: pa.Table) -> str:
    """``"testing"`` when the file holds the testing database's columns, else ``"recording"``."""
    return "testing" if all(c in table.column_names for c in TESTING_COLUMNS) else "recording"


def _require(table: pa.Table, columns: list[str], name: str, what: str) -> None:
    missing = [c for c in columns if c not in table.column_names]
    if missing:
        raise InputError(
            "file", name,
            f"{what}: missing column(s) {', '.join(missing)}; available: "
            f"{', '.join(table.column_names)}",
        )  # fmt: skip


def _finite(table: pa.Table, col: str, name: str) -> FloatArray:
    column = table.column(col)
    try:
        values = np.asarray(
            pc.cast(column, pa.float64()).to_numpy(zero_copy_only=False), dtype=float
        )
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
        values = np.array([_number(v) for v in column.to_pylist()], dtype=float)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise InputError(
            "file", name,
            f"finite numbers in column {col}; row {int(bad[0])} holds "
            f"{column[int(bad[0])].as_py()!r} ({bad.size} bad row(s) in all)",
        )  # fmt: skip
    return values


def _number(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def samples(table: pa.Table, config: StationConfig, name: str) -> dict[str, FloatArray]:
    """The station's sample columns (:data:`SAMPLE_COLUMNS`) of every row of ``table``."""
    out: dict[str, FloatArray] = {}
    if file_format(table) == "testing":
        out["station_time_fh"] = _finite(table, "time_fh", name)
        dp = _finite(table, "dp_hp_filter_pa", name)
        if config.dp_reference == "rated":
            _require(table, ["q_orifice_m3s", "t_oil_c"], name, "dP referred to rated flow")
            q = _finite(table, "q_orifice_m3s", name)
            temp = _finite(table, "t_oil_c", name)
            bad = (q <= 0) | (temp < -80.0) | (temp > 200.0)
            if np.any(bad):
                i = int(np.flatnonzero(bad)[0])
                raise InputError(
                    "file", name,
                    f"delivering flows (q_orifice_m3s > 0) and oil temperatures in [-80, 200] "
                    f"degC to refer the dP to rated flow; row {i} has {q[i]:g} m3/s, "
                    f"{temp[i]:g} degC",
                )  # fmt: skip
            mu = theoretical_viscosity_pa_s(temp, config.fluid)
            mu_ref = float(theoretical_viscosity_pa_s(REFERENCE_TEMPERATURE_C, config.fluid))
            dp = dp * (mu_ref / mu) * (config.rated_flow_m3s / q)
        out["station_dp_pa"] = np.asarray(dp, dtype=float)
        if config.flow_col or config.temperature_col:
            raise InputError(
                "file", name, "records with the store's flow and temperature columns "
                f"({config.flow_col}, {config.temperature_col}): testing-database records "
                "carry neither (a store takes one kind of sample)",
            )  # fmt: skip
        return out
    spec = [config.time_col]
    spec += [config.dp_col] if config.dp_col else [str(config.p_up_col), str(config.p_down_col)]
    spec += [c for c in (config.flow_col, config.temperature_col) if c]
    missing = [c for c in spec if c not in table.column_names]
    if missing:
        lack = [c for c in TESTING_COLUMNS if c not in table.column_names]
        raise InputError(
            "file", name,
            f"the testing-database columns (missing column(s) {', '.join(lack)}) or the store's "
            f"recording columns (missing column(s) {', '.join(missing)}); available: "
            f"{', '.join(table.column_names)}",
        )  # fmt: skip
    _, s_per_unit = time_unit_factor("time_unit", config.time_unit)
    out["station_time_fh"] = _finite(table, config.time_col, name) * (s_per_unit / 3600.0)
    if config.dp_col:
        dp = _finite(table, config.dp_col, name)
    else:
        dp = _finite(table, str(config.p_up_col), name) - _finite(
            table, str(config.p_down_col), name
        )
    out["station_dp_pa"] = np.asarray(dp_to_pa(dp, config.dp_unit), dtype=float)
    if config.flow_col:
        out["station_flow"] = _finite(table, config.flow_col, name)
    if config.temperature_col:
        out["station_temperature_c"] = _finite(table, config.temperature_col, name)
    return out


def _ids(table: pa.Table, col: str, name: str) -> NDArray[np.str_]:
    column = table.column(col)
    if column.null_count:
        i = int(np.flatnonzero(column.is_null().to_numpy(zero_copy_only=False))[0])
        raise InputError("file", name, f"a {col} on every row; row {i} has none")
    v = np.asarray(column.to_numpy(zero_copy_only=False))
    if v.dtype.kind == "f" and bool(np.all(v == np.round(v))):
        v = v.astype(np.int64)  # 7.0 -> "7", as the same id written as an integer
    return np.char.strip(v.astype(str))


def split_units(table: pa.Table, config: StationConfig, name: str) -> list[UnitRecords]:
    """Validate a record file and split it per unit (rows in file order, sample columns added).

    Per unit, times must not go backwards from row to row, each flight's rows come together
    and its flights do not overlap in time (each one's first sample after the previous one's
    last)."""
    if table.num_rows == 0:
        raise InputError("file", name, "at least one record row")
    unit_col = "unit_id" if "unit_id" in table.column_names else "history_id"
    if unit_col not in table.column_names or "flight_id" not in table.column_names:
        _require(table, ["unit_id", "flight_id"], name, "per-flight records")
    extra = samples(table, config, name)
    units = _ids(table, unit_col, name)
    flights_all = _ids(table, "flight_id", name)
    drop = [c for c in (*SAMPLE_COLUMNS, "unit_id", "flight_id") if c in table.column_names]
    base = table.drop_columns(drop)
    base = base.add_column(0, "unit_id", pa.array(units.tolist(), pa.string()))
    base = base.add_column(1, "flight_id", pa.array(flights_all.tolist(), pa.string()))
    for c, v in extra.items():
        base = base.append_column(c, pa.array(v, pa.float64()))
    values = np.column_stack(list(extra.values()))
    out = []
    for unit in np.unique(units):
        idx = np.flatnonzero(units == unit)
        t = values[idx, 0]
        back = np.flatnonzero(np.diff(t) < 0)
        if back.size:
            raise InputError(
                "file", name,
                f"times that do not go backwards; unit {unit}: row {int(idx[back[0] + 1])} at "
                f"{t[back[0] + 1]:g} fh after {t[back[0]]:g} fh",
            )  # fmt: skip
        fl = flights_all[idx]
        starts = np.flatnonzero(np.r_[True, fl[1:] != fl[:-1]])
        ends = np.r_[starts[1:], fl.size]
        firsts = fl[starts].tolist()
        if len(set(firsts)) != len(firsts):
            again = next(f for f in firsts if firsts.count(f) > 1)
            raise InputError(
                "file", name,
                f"each flight's rows together; unit {unit}: flight {again} is interleaved with "
                "another",
            )  # fmt: skip
        flights = []
        for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
            digest = hashlib.sha256(np.ascontiguousarray(values[idx[a:b]]).tobytes())
            flights.append(Flight(str(fl[a]), float(t[a]), float(t[b - 1]), b - a,
                                  digest.hexdigest()[:32]))  # fmt: skip
        for f0, f1 in zip(flights[:-1], flights[1:], strict=True):
            if f1.t_first <= f0.t_last:
                raise InputError(
                    "file", name,
                    f"flights that do not overlap in time; unit {unit}: flight {f1.flight_id} "
                    f"starts at {f1.t_first:g} fh, not after flight {f0.flight_id} ends "
                    f"({f0.t_last:g} fh)",
                )  # fmt: skip
        rows = base if idx.size == base.num_rows else base.take(pa.array(idx))
        out.append(UnitRecords(str(unit), rows, tuple(flights)))
    return out


def sample_columns(config: StationConfig) -> list[str]:
    """The sample columns a store's parts hold (flow and temperature when the store's
    recording columns name them)."""
    cols = list(SAMPLE_COLUMNS[:2])
    cols += ["station_flow"] if config.flow_col else []
    return cols + (["station_temperature_c"] if config.temperature_col else [])


def aggregate(columns: dict[str, Any]) -> pd.DataFrame:
    """Samples in time order from the station's columns (arrays, rows in time order): rows of
    one time averaged (their mean, summed in row order)."""
    cols = [c for c in SAMPLE_COLUMNS if c in columns]
    v = np.column_stack([np.asarray(columns[c], dtype=float) for c in cols])
    if len(v) < 2 or np.all(np.diff(v[:, 0]) > 0):
        return pd.DataFrame({c: v[:, i] for i, c in enumerate(cols)})
    order = np.argsort(v[:, 0], kind="stable")
    v = v[order]
    start = np.flatnonzero(np.r_[True, v[1:, 0] != v[:-1, 0]])
    means = np.add.reduceat(v, start, axis=0) / np.diff(np.r_[start, len(v)])[:, None]
    means[:, 0] = v[start, 0]
    return pd.DataFrame({c: means[:, i] for i, c in enumerate(cols)})


def training_runs(
    table: pa.Table, config: StationConfig, name: str
) -> tuple[list[RecordedRun], list[str]]:
    """Run-to-failure training runs from a table of records: one run per history (testing
    format: ``history_id``/``unit_id``, the failing histories only) or per unit (recording
    format with a ``unit_id``; else the whole file). Returns (runs whose dP reaches the
    failure dP, names of the others)."""
    if file_format(table) == "testing" and "healthy" in table.column_names:
        healthy = np.asarray(table.column("healthy").to_numpy(zero_copy_only=False), dtype=bool)
        table = table.filter(pa.array(~healthy))
    key = next((c for c in ("unit_id", "history_id") if c in table.column_names), None)
    if key is None:
        groups = [(name, table)]
    else:
        ids = _ids(table, key, name)
        groups = [(f"{name}:{k}", table.filter(pa.array(ids == k))) for k in _natural(ids)]
    runs, skipped = [], []
    for run_name, g in groups:
        s = aggregate(samples(g, config, run_name))
        run = RecordedRun(
            str(run_name),
            s["station_time_fh"].to_numpy(dtype=float),
            s["station_dp_pa"].to_numpy(dtype=float),
            s["station_flow"].to_numpy(dtype=float) if "station_flow" in s else None,
        )
        if (
            len(run) >= 2
            and np.all(np.diff(run.time) > 0)
            and np.isfinite(run.first_crossing(config.failure_dp_pa))
        ):
            runs.append(run)
        else:
            skipped.append(str(run_name))
    return runs, skipped


def _natural(ids: NDArray[np.str_]) -> list[str]:
    """The distinct ids, numbers in numeric order ("2" before "10")."""
    distinct = sorted(set(ids.tolist()))
    return sorted(distinct, key=lambda v: (0, int(v), v) if v.isdigit() else (1, 0, v))
