"""The fleet's register and maintenance log: units, their filter elements, replacements.

A unit is registered once (``fleet register``) with its first element, installed at an optional
flight-hour reading (records before it are not that element's). ``fleet replace UNIT --at FH``
closes the current element at FH and installs a new one there: records at or after FH belong
to the new element, whose monitor starts afresh. Each change is one transaction, logged.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pcm_phm.errors import InputError, is_number
from pcm_phm.station.records import read_table
from pcm_phm.station.store import Store, now_iso


def _empty_status(unit: str, element: int, installed: float | None) -> tuple[Any, ...]:
    return (unit, element, installed, *([None] * 12), "no_data", None, None, None, now_iso())


def units_from_file(path: str | os.PathLike[str]) -> list[str]:
    """Unit ids from a file: a CSV/Parquet table with a ``unit_id`` column, or a text file of
    one id a line (blank lines and ``#`` comments skipped)."""
    p = Path(path)
    if p.suffix.lower() in (".csv", ".parquet", ".pq"):
        table = read_table(p)
        if "unit_id" not in table.column_names:
            raise InputError("units_file", str(path), "a table with a unit_id column")
        return [str(u).strip() for u in table.column("unit_id").to_pylist() if u is not None]
    if not p.is_file():
        raise InputError("units_file", str(path), "an existing file of unit ids")
    lines = [line.split("#")[0].strip() for line in p.read_text(encoding="utf-8").splitlines()]
    return [line for line in lines if line]


def register_units(
    store: Store, units: Sequence[str], installed_at_fh: float | None = None
) -> dict[str, list[str]]:
    """Register ``units`` (their first element installed at ``installed_at_fh``, or holding
    every record when None): ``{"registered": [...], "known": [...]}``."""
    if installed_at_fh is not None and not (
        is_number(installed_at_fh) and math.isfinite(installed_at_fh)
    ):
        raise InputError("installed_at", installed_at_fh, "a flight-hour reading [fh]")
    ids = [str(u).strip() for u in units]
    bad = [u for u in ids if not u]
    if bad or not ids:
        raise InputError("units", list(units), "one or more non-empty unit ids")
    out: dict[str, list[str]] = {"registered": [], "known": []}
    with contextlib.closing(store.connect()) as conn, store.transaction(conn):
        known = set(store.units(conn))
        for u in dict.fromkeys(ids):
            if u in known:
                out["known"].append(u)
                continue
            conn.execute("INSERT INTO units (unit_id, registered_at) VALUES (?, ?)", (u, now_iso()))
            conn.execute(
                "INSERT INTO elements VALUES (?, 0, ?, NULL, ?, ?)",
                (u, installed_at_fh, now_iso(), "registered"),
            )
            conn.execute(
                f"INSERT INTO statuses VALUES ({', '.join('?' * 20)})",
                _empty_status(u, 0, installed_at_fh),
            )
            store.log(conn, "register", u, f"element 0 installed at {installed_at_fh}")
            out["registered"].append(u)
    return out


def log_replacement(store: Store, unit: str, at_fh: float, note: str = "") -> dict[str, Any]:
    """Close ``unit``'s current element at ``at_fh`` and install a new one there."""
    if not (is_number(at_fh) and math.isfinite(at_fh)):
        raise InputError("at", at_fh, "a flight-hour reading [fh]")
    with contextlib.closing(store.connect()) as conn, store.transaction(conn):
        row = conn.execute(
            "SELECT element, installed_at_fh FROM elements WHERE unit_id = ? "
            "ORDER BY element DESC LIMIT 1",
            (unit,),
        ).fetchone()
        if row is None:
            raise InputError("unit", unit, "a registered unit (fleet register UNIT)")
        element, installed = int(row[0]), row[1]
        if installed is not None and not at_fh > installed:
            raise InputError(
                "at", at_fh, f"a time after the current element's installation ({installed:g} fh)"
            )
        conn.execute(
            "UPDATE elements SET removed_at_fh = ? WHERE unit_id = ? AND element = ?",
            (float(at_fh), unit, element),
        )
        conn.execute(
            "INSERT INTO elements VALUES (?, ?, ?, NULL, ?, ?)",
            (unit, element + 1, float(at_fh), now_iso(), note or "replaced"),
        )
        conn.execute(
            f"INSERT OR REPLACE INTO statuses VALUES ({', '.join('?' * 20)})",
            _empty_status(unit, element + 1, float(at_fh)),
        )
        store.log(conn, "replace", unit, f"element {element} removed, {element + 1} installed "
                  f"at {at_fh:g} fh {note}".strip())  # fmt: skip
    return {"unit_id": unit, "removed_element": element, "element": element + 1, "at_fh": at_fh}
