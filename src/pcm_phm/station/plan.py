"""The fleet's table and the replacement plan, read from a store (never written).

The plan for the next inspection at T (one flight-hour reading for every unit, or one per
unit): the filters whose ``replace_before`` (time + the RUL's 5th percentile: P(EoL ≤
replace_before) = 5 %, the rule of ``assess`` and of the maintenance study) falls before T, or
that must be replaced now, each with its risk P(EoL ≤ T | EoL > a) at its latest sample a, the
chance of reaching the failure dP before the inspection if it is not replaced sooner.
"""

from __future__ import annotations

import contextlib
import json
import math
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd

from pcm_phm.errors import InputError, is_number
from pcm_phm.station.engine import conditional_risk
from pcm_phm.station.records import read_table
from pcm_phm.station.store import Store

FLEET_COLUMNS = (
    "unit_id", "element", "installed_at_fh", "data_until_fh", "time_fh", "decision", "alarm",
    "confidence", "rul_median_fh", "rul_p05_fh", "rul_p95_fh", "replace_before_fh",
    "risk_next_check", "risk_next_inspection", "detection_time_fh", "failed_time_fh",
)  # fmt: skip


def fleet_table(store: Store) -> pd.DataFrame:
    """One row per registered unit: its current element's status (:data:`FLEET_COLUMNS`, plus
    ``eol_quantiles_fh``, a list or None)."""
    with contextlib.closing(store.connect()) as conn:
        df = pd.read_sql_query(
            "SELECT * FROM statuses WHERE unit_id IN (SELECT unit_id FROM units) ORDER BY unit_id",
            conn,
        )
    df["alarm"] = df["alarm"].fillna(0).astype(bool)
    df["eol_quantiles_fh"] = [
        json.loads(q) if isinstance(q, str) else None for q in df["eol_quantiles_fh"]
    ]
    for c in FLEET_COLUMNS:
        if c not in ("unit_id", "decision", "alarm", "element"):
            df[c] = pd.to_numeric(df[c], errors="coerce").astype(float)
    return df[[*FLEET_COLUMNS, "eol_quantiles_fh"]]


def records(df: pd.DataFrame) -> list[dict[str, Any]]:
    """The rows of ``df`` as dicts (column -> value)."""
    return cast(list[dict[str, Any]], df.to_dict("records"))


def inspection_times(next_inspection: Any, units: list[str]) -> dict[str, float]:
    """Each unit's next inspection [fh]: one number for every unit, a mapping unit -> FH, or a
    CSV/Parquet file with ``unit_id`` and ``next_inspection_fh`` columns."""
    if is_number(next_inspection):
        if not math.isfinite(float(next_inspection)):
            raise InputError("next_inspection", next_inspection, "a flight-hour reading [fh]")
        return dict.fromkeys(units, float(next_inspection))
    if isinstance(next_inspection, dict):
        return {str(k): float(v) for k, v in next_inspection.items()}
    path = Path(str(next_inspection))
    if not path.is_file():
        raise InputError(
            "next_inspection", str(next_inspection),
            "a flight-hour reading [fh] or a file with unit_id, next_inspection_fh columns",
        )  # fmt: skip
    table = read_table(path)
    if not {"unit_id", "next_inspection_fh"} <= set(table.column_names):
        raise InputError("next_inspection", str(path), "a file with unit_id, next_inspection_fh")
    ids = [str(u) for u in table.column("unit_id").to_pylist()]
    fh = [float(v) for v in table.column("next_inspection_fh").to_pylist()]
    return dict(zip(ids, fh, strict=True))


PLAN_COLUMNS = (
    "unit_id", "element", "next_inspection_fh", "data_until_fh", "replace_before_fh",
    "rul_p05_fh", "rul_median_fh", "risk_before_inspection", "decision",
)  # fmt: skip


def replacement_plan(fleet: pd.DataFrame, next_inspection: Any) -> pd.DataFrame:
    """The filters to replace at (or before) the next inspection (:data:`PLAN_COLUMNS`),
    most urgent first (earliest ``replace_before``)."""
    at = inspection_times(next_inspection, list(fleet["unit_id"]))
    rows = []
    for r in records(fleet):
        t_next = at.get(str(r["unit_id"]))
        if t_next is None:
            continue
        failed = math.isfinite(r["failed_time_fh"])
        before = float(r["replace_before_fh"])
        due = (
            failed or r["decision"] == "replace_now" or (math.isfinite(before) and before < t_next)
        )
        if not due:
            continue
        q = r["eol_quantiles_fh"]
        risk = 1.0 if failed or q is None else conditional_risk(
            np.asarray(q, dtype=float), float(r["data_until_fh"]), t_next
        )  # fmt: skip
        rows.append({
            "unit_id": r["unit_id"], "element": int(r["element"]), "next_inspection_fh": t_next,
            "data_until_fh": r["data_until_fh"], "replace_before_fh": before,
            "rul_p05_fh": r["rul_p05_fh"], "rul_median_fh": r["rul_median_fh"],
            "risk_before_inspection": risk, "decision": r["decision"],
        })  # fmt: skip
    df = pd.DataFrame(rows, columns=list(PLAN_COLUMNS))
    return df.sort_values(["replace_before_fh", "unit_id"], kind="stable").reset_index(drop=True)


def inspection_risks(fleet: pd.DataFrame, next_inspection: Any) -> list[float]:
    """P(EoL ≤ next inspection | alive at the latest sample) of every unit of ``fleet`` [-]
    (NaN without a prediction, 1 once failed)."""
    at = inspection_times(next_inspection, list(fleet["unit_id"]))
    out = []
    for r in records(fleet):
        t_next = at.get(str(r["unit_id"]), math.nan)
        if math.isfinite(r["failed_time_fh"]):
            out.append(1.0)
        elif r["eol_quantiles_fh"] is None or not math.isfinite(t_next):
            out.append(math.nan)
        else:
            q = np.asarray(r["eol_quantiles_fh"], dtype=float)
            out.append(conditional_risk(q, float(r["data_until_fh"]), t_next))
    return out


def trends(store: Store, unit_id: str | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The stored rows and blocks (of one unit, or all), ordered by unit, element, time."""
    where, args = ("WHERE unit_id = ?", (unit_id,)) if unit_id is not None else ("", ())
    with contextlib.closing(store.connect()) as conn:
        rows = pd.read_sql_query(
            f"SELECT * FROM rows {where} ORDER BY unit_id, element, time_fh", conn, params=args
        )
        blocks = pd.read_sql_query(
            f"SELECT * FROM blocks {where} ORDER BY unit_id, element, time_fh", conn, params=args
        )
    for df in (rows, blocks):
        for c in df.columns:
            if c not in ("unit_id", "element"):
                df[c] = pd.to_numeric(df[c], errors="coerce").astype(float)
    return rows, blocks
