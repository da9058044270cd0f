"""The report's sensor-study section: detection and RUL accuracy per filter ΔP sensor class."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pcm_phm.report.maintenance import _with_ci, optional_json

COLUMNS = (
    ("detection_degradation_median", ".3f"),
    ("false_alarm_rate_upper95", ".3f"),
    ("ra_lambda", ".3f"),
    ("coverage_90", ".3f"),
    ("alpha_lambda_pass_rate", ".2f"),
)


def _verdict(rows: list[Mapping[str, Any]]) -> list[str]:
    """One sentence per feature: what the sensor of the largest total error band costs against
    the most accurate one."""
    out = []
    for feat in sorted({str(r["feature"]) for r in rows}):
        # within one procedure (as the monitor reads today, when the study has it)
        procs = {str(r.get("procedure", "all")) for r in rows if r["feature"] == feat}
        proc = "all" if "all" in procs else sorted(procs)[0]
        mine = sorted(
            (r for r in rows if r["feature"] == feat and str(r.get("procedure", "all")) == proc),
            key=_teb,
        )
        first, last = mine[0], mine[-1]
        if first is last:
            continue
        det0, det1 = (
            first.get("detection_degradation_median"),
            last.get("detection_degradation_median"),
        )
        ra0, ra1 = first.get("ra_lambda"), last.get("ra_lambda")
        if not all(isinstance(v, int | float) for v in (det0, det1, ra0, ra1)):
            continue
        out.append(
            f"{feat}, read {proc}: the {_label(last)} filter ΔP sensor (total error band "
            f"{_teb(last):.2g} % FS) "
            f"instead of the {_label(first)} one ({_teb(first):.2g} % FS) detects at a degradation "
            f"of {det1:.2f} instead of {det0:.2f} and its RA at the λ points is {ra1:.2f} instead "
            f"of {ra0:.2f}."
        )
    return out


def _recommendation(rec: Mapping[str, Any]) -> str:
    """The sensor study's recommendation for one feature, as a sentence."""
    goals = rec.get("goals") or {}
    det, ra = goals.get("detection_degradation_median"), goals.get("ra_lambda")
    what = f"detection below {det:g} of critical, RA at the λ points ≥ {ra:g}"
    how = f", read {rec['procedure']}" if rec.get("procedure") else ""
    where = (
        f"{rec['sensor']}, 0–{float(rec['range_pa']) / 1e5:g} bar (total error band "
        f"{float(rec['teb_pct_fs']):.3g} % FS){how}"
        if rec.get("sensor") is not None
        else "—"
    )
    if rec.get("meets_goals"):
        return f"{rec['feature']}: the cheapest filter ΔP sensor that meets the goals ({what}) is {where}."
    missed = rec.get("missed_by") or {}
    parts = [
        f"detection by {missed['detection_degradation_median']:.3f}"
        if "detection_degradation_median" in missed else "",
        f"RA by {missed['ra_lambda']:.3f}" if "ra_lambda" in missed else "",
    ]  # fmt: skip
    by = ", ".join(p for p in parts if p)
    return (
        f"{rec['feature']}: no sensor meets the goals ({what}); the nearest, {where}, misses {by}."
    )


def _teb(row: Mapping[str, Any]) -> float:
    """A row's total error band [% FS] (its accuracy for a study written before the classes)."""
    return float(row.get("teb_pct_fs", row["accuracy_pct_fs"]))


def _label(row: Mapping[str, Any]) -> str:
    return str(row.get("sensor") or f"{row['accuracy_pct_fs']:g} % FS")


def sensor_context(root: Path) -> dict[str, Any] | None:
    """Template context of ``root/sensor_study.json`` (None when the study has none)."""
    data = optional_json(root / "sensor_study.json", "rows")
    if data is None or not isinstance(data["rows"], list):
        return None
    rows = []
    order = lambda r: (str(r["feature"]), _teb(r), str(r.get("procedure", "all")))  # noqa: E731
    for r in sorted(data["rows"], key=order):
        rows.append(
            {
                "feature": r["feature"],
                "sensor": _label(r),
                "accuracy": f"{r['accuracy_pct_fs']:g}",
                "teb": f"{_teb(r):.3g}",
                "range": f"{float(r.get('range_bar', 10.0)):g}",
                "procedure": str(r.get("procedure", "all")),
                "offset": f"{r['offset_std_pa']:.0f}",
                "base": r["accuracy_fs"] == data.get("base_accuracy_fs")
                and not r.get("sensor_class"),
                "cells": [_with_ci(r, key, fmt) for key, fmt in COLUMNS],
            }
        )
    return {
        "rows": rows,
        "fleet": data.get("fleet", "development"),
        "particles": data.get("particles"),
        "base_pct": 100.0 * float(data.get("base_accuracy_fs") or 0.0),
        "verdicts": _verdict(list(data["rows"])),
        "recommendations": [_recommendation(r) for r in data.get("recommendations") or []],
        "held_out": _held_out(root),
    }


def _held_out(root: Path) -> list[str]:
    """One sentence per feature: its recommended sensor on the evaluation fleet
    (``sensor_evaluation.json``; none when the study has not read it)."""
    data = optional_json(root / "sensor_evaluation.json", "rows")
    out = []
    for r in (data or {}).get("rows") or []:
        det, ra = r.get("detection_degradation_median"), r.get("ra_lambda")
        fa, fa_up = r.get("false_alarm_rate"), r.get("false_alarm_rate_upper95")
        if not all(isinstance(v, int | float) for v in (det, ra, fa, fa_up)):
            continue
        lo, hi = (r.get("ra_lambda_ci") or [float("nan")] * 2)[:2]
        out.append(
            f"{r['feature']} on the held-out evaluation fleet with {_label(r)}, "
            f"0–{float(r['range_bar']):g} bar, read {r.get('procedure', 'all')}: detection at a "
            f"degradation of {det:.3f}, RA at the λ points {ra:.3f} [{lo:.3f}, {hi:.3f}], "
            f"false alarms {fa:.3f} (upper 95 % {fa_up:.3f})."
        )
    return out


def envelope_context(root: Path) -> dict[str, Any] | None:
    """Template context of ``root/temperature_envelope.json`` (None when the study has none)."""
    data = optional_json(root / "temperature_envelope.json", "features")
    if data is None or not isinstance(data["features"], Mapping) or not data["features"]:
        return None
    feats = data["features"]
    names = list(feats)
    temps = feats[names[0]]["temperatures_c"]
    rows = []
    for i, t in enumerate(temps):
        rows.append(
            {
                "temperature": f"{t:g}",
                "cells": [f"{feats[n]['sensitivity'][i]:.3f}" for n in names],
            }
        )
    lo, hi = data.get("valid_window_c", [None, None])
    return {
        "columns": [n.replace("_at_reference", " at reference") for n in names],
        "rows": rows,
        "reference_c": data.get("reference_c"),
        "window": f"{lo:g}–{hi:g} °C" if lo is not None else "",
        "in_window": {n: f"{feats[n]['sensitivity_max_in_window']:.3f}" for n in names},
    }
