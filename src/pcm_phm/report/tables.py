"""The report's tables as rows for the template: results beside the paper and the goals, further
metrics, headline cards, fleets, the feature ranking, stage timings, the configuration and the
PHME20 validation.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

from pcm_phm.report.formatting import (
    _as_number,
    format_interval,
    format_seconds,
    format_value,
    metric_spec,
)
from pcm_phm.report.goals import (
    CI_SUFFIX,
    FEATURES,
    GOALS,
    PAPER_REFERENCE,
    PHME20_RA_GOAL,
    RESULT_KEYS,
    Goal,
)

RANKING_COLUMNS: Final[tuple[str, ...]] = (
    "monotonicity",
    "trendability",
    "prognosability",
    "fisher",
    "snr",
    "spearman_occlusion",
    "robustness",
    "score",
)
"""Columns of ``ranking.json`` objects besides ``feature``, in the order shown."""


@dataclass(frozen=True)
class Cell:
    """A formatted table cell with an optional pass/fail mark (True/False/None)."""

    text: str
    ok: bool | None = None
    title: str = ""
    ci: str = ""


def _fleet_cell(summary: Mapping[str, Any] | None, key: str, goal: Goal | None = None) -> Cell:
    """One fleet's value of ``key`` with its interval (and the goal mark when ``goal``)."""
    if summary is None:
        return Cell("—")
    value = summary.get(key)
    ci = summary.get(key + CI_SUFFIX)
    if isinstance(value, Mapping | list):
        return Cell(_compact_json(value))
    spec = metric_spec(key, value)
    number = _as_number(value)
    ok = goal.check(number, ci) if goal is not None else None
    text = format_value(value, spec.kind)
    return Cell(text, ok, ci=format_interval(ci, spec.kind) if text != "—" else "")


def results_rows(
    features: Mapping[str, Mapping[str, Any]],
    development: Mapping[str, Mapping[str, Any]] | None = None,
) -> list[dict[str, Any]]:
    """The comparison table: per metric of :data:`RESULT_KEYS` and feature, the evaluation fleet
    (the headline, marked against the goal), the development fleet, the paper and the goal."""
    rows: list[dict[str, Any]] = []
    for key in RESULT_KEYS:
        spec = metric_spec(key)
        per_feature = []
        for name in FEATURES:
            value = _as_number(features[name].get(key))
            goal = GOALS[name].get(key)
            paper = PAPER_REFERENCE[name].get(key)
            better = paper.compare(value, spec.higher_is_better) if paper else None
            per_feature.append(
                {
                    "run": _fleet_cell(features[name], key, goal),
                    "development": _fleet_cell((development or {}).get(name), key),
                    "paper": Cell(paper.text if paper else "—", better),
                    "goal": goal.text if goal else "—",
                }
            )
        rows.append({"label": spec.label, "key": key, "features": per_feature})
    return rows


def extra_metric_rows(
    features: Mapping[str, Mapping[str, Any]],
    development: Mapping[str, Mapping[str, Any]] | None = None,
) -> list[dict[str, Any]]:
    """Further per-feature keys of ``metrics.json`` (beyond :data:`RESULT_KEYS`), formatted with
    their intervals: per feature, the evaluation fleet then the development fleet."""
    keys: list[str] = []
    for fleet in (features, development or {}):
        for name in FEATURES:
            for key, value in fleet.get(name, {}).items():
                if isinstance(value, Mapping):  # e.g. baselines: their own section
                    continue
                if key not in RESULT_KEYS and not key.endswith(CI_SUFFIX) and key not in keys:
                    keys.append(key)
    rows = []
    for key in keys:
        cells = []
        for name in FEATURES:
            cells.append(_fleet_cell(features[name], key))
            cells.append(_fleet_cell((development or {}).get(name), key))
        sample = next((features[n].get(key) for n in FEATURES if features[n].get(key)), None)
        rows.append({"label": metric_spec(key, sample).label, "key": key, "cells": cells})
    return rows


def goal_summary(features: Mapping[str, Mapping[str, Any]]) -> dict[str, int]:
    """Counts of goals met, missed and unavailable over both features."""
    counts = {"met": 0, "missed": 0, "unavailable": 0, "total": 0}
    for name in FEATURES:
        for key, goal in GOALS[name].items():
            summary = features[name]
            ok = goal.check(_as_number(summary.get(key)), summary.get(key + CI_SUFFIX))
            counts["total"] += 1
            counts["met" if ok else "unavailable" if ok is None else "missed"] += 1
    return counts


def headline_cards(features: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The summary's headline numbers: RA and detection per feature, with their intervals and
    goal marks."""
    cards = []
    for key in ("ra_lambda", "detection_degradation_median"):
        spec = metric_spec(key)
        for name in FEATURES:
            value = _as_number(features[name].get(key))
            ci = features[name].get(key + CI_SUFFIX)
            goal = GOALS[name][key]
            paper_key = "ra_mean" if key == "ra_lambda" else key  # the paper's "average RA"
            paper = PAPER_REFERENCE[name][paper_key]
            cards.append(
                {
                    "title": f"{'RA at λ points' if key == 'ra_lambda' else 'Detection at'} · {name}",
                    "value": format_value(value, "percent"),
                    "unit": "of critical" if spec.kind == "percent_critical" else "",
                    "ci": format_interval(ci, "percent"),
                    "ok": goal.check(value, ci),
                    "note": f"goal {goal.text} · paper's average RA {paper.text}"
                    if key == "ra_lambda"
                    else f"goal {goal.text} · paper {paper.text}",
                }
            )
    return cards


def fleet_notes(metrics: Mapping[str, Any]) -> list[dict[str, str]]:
    """One line per fleet of ``metrics.json`` → ``fleets`` (evaluation first): what it holds."""
    fleets = metrics.get("fleets")
    if not isinstance(fleets, Mapping):
        return []
    notes = []
    for name, role in (
        ("evaluation", "headline figures: built after every setting was frozen, read once"),
        ("development", "settings chosen on it (detector, priors, tuner bounds, thresholds)"),
    ):
        info = fleets.get(name)
        if not isinstance(info, Mapping):
            continue
        healthy = f"{info.get('healthy_histories', '?')} healthy"
        if info.get("healthy_max_fh") is not None:
            healthy += f" ({format_value(info['healthy_max_fh'], 'fh')} each)"
        notes.append(
            {
                "name": name,
                "text": f"{info.get('histories', '?')} run-to-failure and {healthy} histories, "
                f"seed {info.get('seed', '?')}, {info.get('database', '?')}/ — {role}",
            }
        )
    return notes


def ranking_rows(ranking: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[dict[str, Any]]]:
    """Columns and rows of the ranking table, best ``score`` first; features that use
    simulation truth (``uses_truth``) come last as references, without a rank.

    One precision per column (:func:`_column_decimals`): 3 decimals for the [-1, 1] criteria,
    3 significant digits of the column's largest value for ratios such as Fisher and SNR.
    """
    extra = []
    for row in ranking:
        for key in row:
            if key in ("feature", "rank", "uses_truth"):  # shown as the rank column instead
                continue
            if key not in RANKING_COLUMNS and key not in extra:
                extra.append(key)
    columns = list(RANKING_COLUMNS) + extra

    def score(row: Mapping[str, Any]) -> float:
        number = _as_number(row.get("score"))
        return -math.inf if number is None else number

    def reference(row: Mapping[str, Any]) -> bool:
        return bool(row.get("uses_truth"))

    # references (simulation truth, e.g. F_true_flow) after the ranked features, without a rank
    ordered = sorted(ranking, key=score, reverse=True)
    ordered = [r for r in ordered if not reference(r)] + [r for r in ordered if reference(r)]
    decimals = {column: _column_decimals([r.get(column) for r in ordered]) for column in columns}
    rows = []
    rank = 0
    for row in ordered:
        cells = []
        for column in columns:
            value = row.get(column)
            number = _as_number(value)
            if isinstance(value, Mapping | list):
                cells.append(Cell(_compact_json(value)))
            elif number is None:
                cells.append(Cell(format_value(value, "plain")))
            else:
                cells.append(Cell(f"{number:.{decimals[column]}f}"))
        if reference(row):
            label: int | str = "ref."
            name = f"{row['feature']} (reference: uses simulation truth)"
        else:
            rank += 1
            label, name = rank, str(row["feature"])
        rows.append({"rank": label, "feature": name, "cells": cells})
    return columns, rows


def _column_decimals(values: Sequence[Any]) -> int:
    """Decimals for a column of numbers: 3 when all |v| < 2, else 3 significant digits of max |v|.

    >>> _column_decimals([0.5, -0.93]), _column_decimals([42.6, 7.04]), _column_decimals([1234.0])
    (3, 1, 0)
    """
    numbers = [abs(n) for n in map(_as_number, values) if n is not None]
    largest = max(numbers, default=0.0)
    if largest < 2.0:
        return 3
    return max(0, 2 - math.floor(math.log10(largest)))


def timing_rows(timings: Any) -> tuple[list[dict[str, Any]], str]:
    """Stage timings [s] with their share of the total, and the formatted total."""
    if not isinstance(timings, Mapping):
        return [], "—"
    numbers = {str(k): _as_number(v) for k, v in timings.items()}
    total = sum(v for v in numbers.values() if v is not None)
    rows = []
    for stage, seconds in numbers.items():
        share = (seconds / total) if (seconds is not None and total > 0) else None
        rows.append(
            {
                "stage": stage,
                "text": format_seconds(seconds) if seconds is not None else "—",
                "seconds": "—" if seconds is None else f"{seconds:.2f}",
                "share": format_value(share, "percent"),
                "bar_pct": 0.0 if share is None else round(100.0 * share, 1),
            }
        )
    return rows, format_seconds(total) if rows else "—"


def _compact_json(value: Any) -> str:
    return json.dumps(value, ensure_ascii=False, sort_keys=True, default=str)


def flatten_config(config: Any, prefix: str = "") -> list[tuple[str, str]]:
    """A nested configuration as ``(dotted.key, value)`` rows; lists stay JSON.

    >>> flatten_config({"a": {"b": 1, "c": [1, 2]}, "d": "x"})
    [('a.b', '1'), ('a.c', '[1, 2]'), ('d', 'x')]
    """
    if not isinstance(config, Mapping):
        return [(prefix or "config", _compact_json(config))] if config is not None else []
    rows: list[tuple[str, str]] = []
    for key, value in config.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, Mapping) and value:
            rows.extend(flatten_config(value, name))
        elif isinstance(value, str):
            rows.append((name, value))
        else:
            rows.append((name, _compact_json(value)))
    return rows


def _is_scalar_table(obj: Mapping[str, Any]) -> bool:
    """Scalars, ``<metric>_ci`` intervals and lists of names (e.g. undetected runs) only."""
    return bool(obj) and all(
        not isinstance(v, Mapping) and (not isinstance(v, list) or k.endswith(CI_SUFFIX))
        for k, v in obj.items()
    )


PHME20_BASELINES: Final[tuple[str, ...]] = (
    "population_mean",
    "population_median",
    "similarity",
    "exponential",
)
"""Baseline columns of the PHME20 tables the method must beat (:mod:`pcm_phm.records.phme20`)."""


def phme20_tables(phme20: Any, title: str = "PHME20") -> list[dict[str, Any]]:
    """Tables of the PHME20 validation: one column per method, one row per metric.

    Expected shape (the records stage's ``phme20.json`` or ``metrics.json`` → ``phme20``)::

        {"method":   {"ra_lambda_0.25": 0.83, "ra_lambda_0.5": 0.86, "ra_lambda_0.75": 0.9,
                      "alpha_lambda_pass_rate": 0.7, "coverage_90": 0.88, "mae_s": 410.0},
         "baseline": {... same keys ...},
         "n_runs": 8}

    Any level whose values are objects of scalars becomes a table (so ``{"validation": {...},
    "leave_one_condition_out": {...}}`` gives two tables); scalars beside them are notes. The
    ``method`` column's RA at λ = 0.5 is marked against :data:`PHME20_RA_GOAL` and must beat
    every baseline column (:data:`PHME20_BASELINES`); ``<metric>_ci`` intervals are shown beside
    their values as ``value [lo, hi]``.
    """
    if not isinstance(phme20, Mapping):
        return []
    if isinstance(phme20.get("baselines"), Mapping):  # baselines.<name> beside the method
        flat = {k: v for k, v in phme20.items() if k != "baselines"}
        flat.update({str(k): v for k, v in phme20["baselines"].items()})
        phme20 = flat
    columns = [k for k, v in phme20.items() if isinstance(v, Mapping) and _is_scalar_table(v)]
    notes = [
        (metric_spec(str(k), v).label, format_value(v, metric_spec(str(k), v).kind))
        for k, v in phme20.items()
        if not isinstance(v, Mapping | list)
    ]
    tables: list[dict[str, Any]] = []
    if columns:
        keys: list[str] = []
        for column in columns:
            for key in phme20[column]:
                if key not in keys and not key.endswith(CI_SUFFIX):
                    keys.append(key)
        rows = []
        for key in keys:
            values = [phme20[c].get(key) for c in columns]
            spec = metric_spec(key, next((v for v in values if v is not None), None))
            cells = []
            for column, value in zip(columns, values, strict=True):
                ok = None
                if key.startswith("ra_lambda") and column == "method":
                    ok = PHME20_RA_GOAL.check(_as_number(value)) if key == "ra_lambda" else True
                    number = _as_number(value)
                    for other in PHME20_BASELINES:
                        base = _as_number(phme20.get(other, {}).get(key))
                        if ok and base is not None and number is not None:
                            ok = number > base
                ci = phme20[column].get(key + CI_SUFFIX)
                text = format_value(value, spec.kind)
                cells.append(
                    Cell(text, ok, ci=format_interval(ci, spec.kind) if text != "—" else "")
                )
            rows.append({"label": spec.label, "cells": cells})
        tables.append(
            {"title": title, "columns": [str(c) for c in columns], "rows": rows, "notes": notes}
        )
    elif notes:
        tables.append({"title": title, "columns": [], "rows": [], "notes": notes})
    for key, value in phme20.items():
        if isinstance(value, Mapping) and key not in columns:
            tables.extend(phme20_tables(value, f"{title} · {str(key).replace('_', ' ')}"))
    return tables
