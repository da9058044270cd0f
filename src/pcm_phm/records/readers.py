"""Readers for recorded filter runs (CSV or Parquet) and the PHME20 data set.

A recorded run is a table with a time column, the filter differential pressure (one ``dp``
column, or an upstream and a downstream pressure whose difference is taken,
``dp = p_up - p_down``) and optional flow and temperature columns. Pressures are converted to
[Pa] at this edge (1 psi = 6894.757 Pa, 1 bar = 1e5 Pa); the time column is read as it is
(:func:`pcm_phm.api.assess` converts it from the stated ``time_unit`` to seconds,
:mod:`pcm_phm.records.checks`).

Every problem in a file raises :class:`pcm_phm.errors.InputError` naming the file and what is
wrong: a missing or unreadable file, a missing column (with the list of the available ones), a
non-numeric column, a NaN (column and row), times that are not strictly increasing, an unknown
pressure unit.

The PHME20 data challenge folder (Cranfield filtration rig; see its README) is loaded by
:func:`load_phme20`: 24 training and 8 validation run-to-failure runs sampled at 10 Hz, end of
life at the first time ``p_up - p_down`` exceeds 20 psi.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from pcm_phm.errors import InputError

PSI_TO_PA = 6894.757293168361  # 1 psi [Pa]
BAR_TO_PA = 1.0e5  # 1 bar [Pa]
KPA_TO_PA = 1.0e3  # 1 kPa [Pa]
DP_UNITS_TO_PA: dict[str, float] = {
    "pa": 1.0,
    "kpa": KPA_TO_PA,
    "bar": BAR_TO_PA,
    "psi": PSI_TO_PA,
    "psid": PSI_TO_PA,  # psi differential: a pressure difference in psi
}


def dp_to_pa(value: float | NDArray[np.float64], unit: str) -> NDArray[np.float64] | float:
    """Convert a pressure from ``unit`` (``pa``, ``kpa``, ``bar``, ``psi`` or ``psid``, the
    psi differential; any case) to [Pa].

    >>> round(float(dp_to_pa(20.0, "psi")), 1)
    137895.1
    >>> float(dp_to_pa(20.0, "psid")) == float(dp_to_pa(20.0, "psi"))
    True
    >>> float(dp_to_pa(1.5, "bar")), float(dp_to_pa(150.0, "kPa"))
    (150000.0, 150000.0)
    """
    return value * _unit_factor(unit)


def pa_to_dp(value_pa: float | NDArray[np.float64], unit: str) -> NDArray[np.float64] | float:
    """Convert a pressure in [Pa] to ``unit`` (inverse of :func:`dp_to_pa`)."""
    return value_pa / _unit_factor(unit)


def _unit_factor(unit: str) -> float:
    key = str(unit).strip().lower()
    if key not in DP_UNITS_TO_PA:
        raise InputError("dp_unit", unit, "one of " + ", ".join(sorted(DP_UNITS_TO_PA)))
    return DP_UNITS_TO_PA[key]


@dataclass(frozen=True)
class ColumnSpec:
    """Which columns of a recorded file hold what.

    Either ``dp_col`` or both ``p_up_col`` and ``p_down_col`` must be given. ``dp_unit`` is the
    unit of the pressure columns (``pa``, ``bar`` or ``psi``).
    """

    time_col: str
    dp_unit: str
    dp_col: str | None = None
    p_up_col: str | None = None
    p_down_col: str | None = None
    flow_col: str | None = None
    temperature_col: str | None = None

    def __post_init__(self) -> None:
        _unit_factor(self.dp_unit)
        if self.dp_col is not None and (self.p_up_col is not None or self.p_down_col is not None):
            raise InputError(
                "dp_col",
                self.dp_col,
                "give either --dp-col or --p-up-col with --p-down-col, not both",
            )
        if self.dp_col is None and (self.p_up_col is None or self.p_down_col is None):
            raise InputError(
                "p_up_col/p_down_col",
                (self.p_up_col, self.p_down_col),
                "give --dp-col, or both --p-up-col and --p-down-col",
            )

    @property
    def columns(self) -> dict[str, str]:
        """Role name -> column name of every column this spec needs."""
        roles = {
            "time_col": self.time_col,
            "dp_col": self.dp_col,
            "p_up_col": self.p_up_col,
            "p_down_col": self.p_down_col,
            "flow_col": self.flow_col,
            "temperature_col": self.temperature_col,
        }
        return {k: v for k, v in roles.items() if v is not None}


@dataclass(frozen=True)
class RecordedRun:
    """One recorded run.

    ``time`` is in the file's own time unit (strictly increasing); ``dp_pa`` the filter
    differential pressure [Pa]; ``flow`` in the file's flow unit (used only as a ratio) or
    ``None``; ``temperature_c`` [degC] or ``None``.
    """

    name: str
    time: NDArray[np.float64]
    dp_pa: NDArray[np.float64]
    flow: NDArray[np.float64] | None = None
    temperature_c: NDArray[np.float64] | None = None
    meta: dict[str, object] = field(default_factory=dict, compare=False)

    def __len__(self) -> int:
        return int(self.time.size)

    def first_crossing(self, threshold_pa: float) -> float:
        """First time ``dp_pa`` is at or above ``threshold_pa`` [time unit]; NaN if it never is
        (the end of life of a run-to-failure record, also when it is the last sample)."""
        above = np.flatnonzero(self.dp_pa >= threshold_pa)
        return float(self.time[above[0]]) if above.size else float("nan")


def _read_table(path: Path) -> pd.DataFrame:
    if not path.exists():
        raise InputError("file", str(path), "an existing CSV or Parquet file")
    if not path.is_file():
        raise InputError("file", str(path), "a file, not a directory")
    suffix = path.suffix.lower()
    try:
        if suffix in (".parquet", ".pq"):
            return pd.read_parquet(path)
        if suffix in (".csv", ".txt", ".gz"):
            return pd.read_csv(path)
    except (OSError, ValueError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError("file", str(path), f"a readable CSV or Parquet file ({reason})") from None
    except Exception as exc:  # pyarrow raises its own types for corrupt Parquet
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError("file", str(path), f"a readable CSV or Parquet file ({reason})") from None
    raise InputError("file", str(path), "a file ending in .csv or .parquet")


def _numeric_column(df: pd.DataFrame, col: str, role: str, path: Path) -> NDArray[np.float64]:
    series = df[col]
    if not pd.api.types.is_numeric_dtype(series) or pd.api.types.is_bool_dtype(series):
        converted = pd.to_numeric(series, errors="coerce")
        bad = np.flatnonzero(converted.isna().to_numpy() & series.notna().to_numpy())
        if bad.size:
            raise InputError(
                role,
                col,
                f"a numeric column in {path.name} (row {int(bad[0])} holds {series.iloc[bad[0]]!r})",
            )
        series = converted
    values = series.to_numpy(dtype=float)
    nan_rows = np.flatnonzero(~np.isfinite(values))
    if nan_rows.size:
        raise InputError(
            role,
            col,
            f"finite numbers in {path.name}; row {int(nan_rows[0])} is {values[nan_rows[0]]} "
            f"({nan_rows.size} bad row(s) in all)",
        )
    return values


def read_run(path: str | Path, spec: ColumnSpec, name: str | None = None) -> RecordedRun:
    """Read one recorded run from CSV or Parquet, validate it and convert pressures to [Pa].

    Rows are data rows counted from 0 (the header is not a row).
    """
    path = Path(path)
    df = _read_table(path)
    available = [str(c) for c in df.columns]
    for role, col in spec.columns.items():
        if col not in df.columns:
            raise InputError(
                role, col, f"a column of {path.name}; available columns: {', '.join(available)}"
            )
    if len(df) < 2:
        raise InputError("file", str(path), "at least 2 data rows")
    time = _numeric_column(df, spec.time_col, "time_col", path)
    steps = np.diff(time)
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0])
        kind = "repeated" if steps[i] == 0 else "decreasing"
        raise InputError(
            "time_col",
            spec.time_col,
            f"strictly increasing times in {path.name}; {kind} time at row {i + 1} "
            f"({time[i + 1]} after {time[i]})",
        )
    factor = _unit_factor(spec.dp_unit)
    if spec.dp_col is not None:
        dp = _numeric_column(df, spec.dp_col, "dp_col", path)
    else:
        assert spec.p_up_col is not None and spec.p_down_col is not None
        dp = _numeric_column(df, spec.p_up_col, "p_up_col", path) - _numeric_column(
            df, spec.p_down_col, "p_down_col", path
        )
    flow = None if spec.flow_col is None else _numeric_column(df, spec.flow_col, "flow_col", path)
    temp = (
        None
        if spec.temperature_col is None
        else _numeric_column(df, spec.temperature_col, "temperature_col", path)
    )
    if temp is not None and (np.any(temp < -273.15) or np.any(temp > 1000.0)):
        raise InputError(
            "temperature_col", spec.temperature_col, "temperatures in degC within [-273.15, 1000]"
        )
    return RecordedRun(
        name=name or path.stem,
        time=time,
        dp_pa=dp * factor,
        flow=flow,
        temperature_c=temp,
        meta={"path": str(path)},
    )


def read_runs(paths: Sequence[str | Path], spec: ColumnSpec) -> list[RecordedRun]:
    """Read several runs; names are the file stems (made unique with their parent folder)."""
    files = [Path(p) for p in paths]
    stems = [p.stem for p in files]
    names = [f"{p.parent.name}/{p.stem}" if stems.count(p.stem) > 1 else p.stem for p in files]
    return [read_run(p, spec, name=n) for p, n in zip(files, names, strict=True)]


# --------------------------------------------------------------------------------------------
# PHME20
PHME20_SPEC = ColumnSpec(
    time_col="Time(s)",
    dp_unit="psi",
    p_up_col="Upstream_Pressure(psi)",
    p_down_col="Downstream_Pressure(psi)",
    flow_col="Flow_Rate(ml/m)",
)
PHME20_FAILURE_DP_PSI = 20.0  # end of life: first time p_up - p_down > 20 psi (README)
# Conditions (README table): sample number -> (particle size, solid ratio [%]).
_PHME20_RATIOS = (0.400, 0.425, 0.450, 0.475)


def phme20_condition(sample: int) -> tuple[str, float]:
    """(particle size ``small``/``large``, solid ratio [%]) of PHME20 sample number ``sample``.

    >>> phme20_condition(6)
    ('small', 0.425)
    >>> phme20_condition(45)
    ('large', 0.475)
    """
    if 1 <= sample <= 16:
        return "small", _PHME20_RATIOS[(sample - 1) // 4]
    if 33 <= sample <= 48:
        return "large", _PHME20_RATIOS[(sample - 33) // 4]
    raise InputError("sample", sample, "a PHME20 sample number in 1-16 or 33-48")


@dataclass(frozen=True)
class Phme20Data:
    """The PHME20 runs: ``training`` (24) and ``validation`` (8), each run's ``meta`` holding
    ``split``, ``sample``, ``size``, ``solid_ratio`` and ``condition`` (e.g. ``small-0.425``)."""

    training: tuple[RecordedRun, ...]
    validation: tuple[RecordedRun, ...]
    failure_dp_pa: float = PHME20_FAILURE_DP_PSI * PSI_TO_PA


def load_phme20(data_dir: str | Path) -> Phme20Data:
    """Load the PHME20 folder (``Training/{Small,Large}/SampleNN.csv``, ``Validation/...``)."""
    root = Path(data_dir)
    if not root.is_dir():
        raise InputError("data", str(root), "the PHME20 folder (with Training/ and Validation/)")
    out: dict[str, list[RecordedRun]] = {"Training": [], "Validation": []}
    for split in out:
        files = sorted((root / split).glob("*/Sample*.csv"))
        for path in files:
            match = re.fullmatch(r"Sample(\d+)", path.stem)
            if match is None:
                continue
            sample = int(match.group(1))
            size, ratio = phme20_condition(sample)
            run = read_run(path, PHME20_SPEC, name=path.stem)
            run.meta.update(
                split=split.lower(),
                sample=sample,
                size=size,
                solid_ratio=ratio,
                condition=f"{size}-{ratio:.3f}",
            )
            out[split].append(run)
    if not out["Training"] or not out["Validation"]:
        raise InputError(
            "data",
            str(root),
            "a folder holding Training/*/SampleNN.csv and Validation/*/SampleNN.csv",
        )
    return Phme20Data(training=tuple(out["Training"]), validation=tuple(out["Validation"]))
