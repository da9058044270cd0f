"""The report's side-by-side section: the prognosis beside every baseline, on the same predictions.

Reads ``metrics.json`` only: each fleet's ``features.<F>`` (the method) and
``features.<F>.baselines.<name>`` (:mod:`pcm_phm.pcm.baselines`), and ``phme20.<split>.method``
beside ``phme20.<split>.baselines.<name>`` (:mod:`pcm_phm.records.phme20`). One table per fleet
and feature (rows: predictors; columns: the λ-point headline and its companions, each with its
95 % interval) and one figure of ``ra_lambda`` with its interval for every predictor and data set.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pcm_phm.io import save_figure_atomic
from pcm_phm.report.formatting import format_interval, format_value

COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("ra_lambda", "RA at λ points (mean)", "percent"),
    ("ra_lambda_0.25", "RA λ 0.25", "percent"),
    ("ra_lambda_0.5", "RA λ 0.5", "percent"),
    ("ra_lambda_0.75", "RA λ 0.75", "percent"),
    ("ra_mean_0.9", "mean RA to λ 0.9", "percent"),
    ("alpha_lambda_pass_rate", "α-λ pass (λ 0.5)", "percent"),
    ("coverage_90", "90 % coverage", "percent"),
)
"""(key, column label, display kind) of the side-by-side tables."""

FLOOR = -0.2
"""Left end of the figure's RA axis [-]; lower values and bounds are drawn at it."""
METHOD = "particle filter (physics prior)"
"""Label of the chain's own prediction when it is the particle filter alone."""
POOLED = "pooled: particle filter + population"
"""Label of the chain's prediction pooled with the training set's similarity posterior."""


def _cell(summary: Mapping[str, Any], key: str) -> dict[str, Any]:
    value = summary.get(key)
    text = format_value(value, "percent")
    ci = summary.get(f"{key}_ci")
    ok = (
        isinstance(ci, list | tuple)
        and len(ci) == 2
        and all(isinstance(c, int | float) for c in ci)
    )
    return {
        "text": text,
        "ci": format_interval(ci, "percent") if text != "—" else "",
        "v": value,
        "ci_raw": (float(ci[0]), float(ci[1])) if ok and ci is not None else None,
    }


def _method_label(weight: Any) -> str:
    if isinstance(weight, int | float) and weight > 0:
        return f"{POOLED} (w = {weight:g})"
    return METHOD


def _rows(
    method: Mapping[str, Any], baselines: Mapping[str, Any], weight: Any = None
) -> list[dict[str, Any]]:
    label = _method_label(weight)
    rows = [{"name": label, "method": True, "cells": [_cell(method, k) for k, _, _ in COLUMNS]}]
    for name, s in baselines.items():
        if isinstance(s, Mapping):
            cells = [_cell(s, k) for k, _, _ in COLUMNS]
            rows.append({"name": name.replace("_", " "), "method": False, "cells": cells})
    best = _best(rows)
    for row in rows:
        row["best"] = row["name"] == best
    return rows


def _best(rows: list[dict[str, Any]]) -> str | None:
    def headline(row: dict[str, Any]) -> float:
        v = row["cells"][0]["v"]
        return float(v) if isinstance(v, int | float) and math.isfinite(v) else -math.inf

    top = max(rows, key=headline, default=None)
    return None if top is None or headline(top) == -math.inf else str(top["name"])


def _tables(metrics: Mapping[str, Any]) -> list[dict[str, Any]]:
    tables = []
    fleets = (("evaluation fleet (held out)", metrics.get("features")),
              ("development fleet (leave one history out)",
               (metrics.get("development") or {}).get("features")))  # fmt: skip
    for fleet, features in fleets:
        if not isinstance(features, Mapping):
            continue
        for feat, summary in features.items():
            base = summary.get("baselines") if isinstance(summary, Mapping) else None
            if isinstance(base, Mapping) and base:
                rows = _rows(summary, base, summary.get("population_weight"))
                tables.append({"title": f"{feat} · {fleet}", "rows": rows})
    phme20 = metrics.get("phme20")
    if isinstance(phme20, Mapping):
        for split, label in (("validation", "held-out validation runs"),
                             ("loco", "leave one condition out, training runs")):  # fmt: skip
            s = phme20.get(split)
            if isinstance(s, Mapping) and isinstance(s.get("method"), Mapping):
                weight = (phme20.get("config") or {}).get("population_weight")
                rows = _rows(s["method"], s.get("baselines") or {}, weight)
                tables.append({"title": f"PHME20 · {label}", "rows": rows})
    return tables


def baselines_context(metrics: Mapping[str, Any]) -> dict[str, Any] | None:
    """Template context of the side-by-side section (None when no fleet has baselines)."""
    tables = _tables(metrics)
    if not tables:
        return None
    return {"columns": [label for _, label, _ in COLUMNS], "tables": tables}


def plot_baselines(metrics: Mapping[str, Any], path: str | os.PathLike[str]) -> Path | None:
    """``ra_lambda`` with its 95 % interval for the method and each baseline, one panel per
    data set (fleet and feature, PHME20 split); written atomically as PNG (None without data)."""
    tables = _tables(metrics)
    if not tables:
        return None
    # lazy: matplotlib (about 0.3 s) only when a figure is drawn (pyplot after the Agg backend)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(tables)
    ncol = min(3, n)
    nrow = int(np.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.4 * ncol, 2.6 * nrow), squeeze=False)
    for ax, table in zip(axes.ravel(), tables, strict=False):
        names, values, lo, hi = [], [], [], []
        for row in table["rows"]:
            cell = row["cells"][0]
            v = cell["v"]
            if not isinstance(v, int | float) or not math.isfinite(v):
                continue
            names.append(row["name"])
            shown = max(float(v), FLOOR)  # RA is unbounded below: the axis stops at FLOOR
            values.append(shown)
            ci = row["cells"][0]["ci_raw"]
            lo.append(shown - max(ci[0], FLOOR) if ci else 0.0)
            hi.append(max(ci[1], FLOOR) - shown if ci else 0.0)
        y = np.arange(len(names))
        first = table["rows"][0]["name"]
        colours = ["C0" if nm == first else "0.55" for nm in names]
        ax.barh(y, values, xerr=[lo, hi], color=colours, capsize=2)
        ax.set_yticks(y, names, fontsize=7)
        ax.invert_yaxis()
        ax.axvline(0.92, color="C3", lw=0.8, ls="--")
        ax.set_xlim(FLOOR, 1.0)
        ax.set_title(table["title"], fontsize=8)
        ax.set_xlabel("RA at λ 0.25/0.5/0.75 (mean) [-]", fontsize=7)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.tight_layout()
    save_figure_atomic(fig, path, dpi=90)
    return Path(path)


def markdown_tables(metrics: Mapping[str, Any]) -> str:
    """The side-by-side tables as Markdown (``python bench/results_tables.py study-output``
    prints them for the results document): value and 95 % interval per column."""
    out = []
    header = "| predictor | " + " | ".join(label for _, label, _ in COLUMNS) + " |"
    rule = "|---" * (len(COLUMNS) + 1) + "|"
    for table in _tables(metrics):
        out += [f"**{table['title']}**", "", header, rule]
        for row in table["rows"]:
            cells = []
            for cell in row["cells"]:
                text = "—" if cell["v"] is None else f"{float(cell['v']):.3f}"
                if cell["ci_raw"] is not None:
                    lo, hi = cell["ci_raw"]
                    text += f" [{lo:.3f}, {hi:.3f}]"
                cells.append(text)
            name = f"**{row['name']}**" if row["best"] else row["name"]
            out.append(f"| {name} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)
