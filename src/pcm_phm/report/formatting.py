"""Metric labels and number formatting for the report: the display spec of a metric key
(:func:`metric_spec`) and its value, interval and duration as text (:func:`format_value`,
:func:`format_interval`, :func:`format_with_interval`, :func:`format_seconds`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Final


@dataclass(frozen=True)
class MetricSpec:
    """How a metric is shown: ``label`` and ``kind`` (see :func:`format_value`)."""

    label: str
    kind: str
    higher_is_better: bool = True


METRIC_SPECS: Final[Mapping[str, MetricSpec]] = MappingProxyType(
    {
        "ra_lambda": MetricSpec("RA at the λ points (mean of λ 0.25, 0.5, 0.75)", "percent"),
        "ra_mean_0.9": MetricSpec("Mean RA of the predictions up to λ = 0.9", "percent"),
        "ra_mean": MetricSpec("Mean RA of every prediction after detection", "percent"),
        "detection_degradation_median": MetricSpec(
            "Median degradation at detection", "percent_critical", higher_is_better=False
        ),
        "false_alarm_rate": MetricSpec(
            "False-alarm rate (healthy histories)", "percent", higher_is_better=False
        ),
        "false_alarm_rate_upper95": MetricSpec(
            "False-alarm rate, one-sided 95 % upper bound", "percent", higher_is_better=False
        ),
        "alpha_lambda_pass_rate": MetricSpec(
            "α-λ accuracy pass rate (undetected histories fail)", "percent"
        ),
        "alpha_lambda_pass_rate_prognosed": MetricSpec(
            "α-λ pass rate among prognosed histories", "percent"
        ),
        "coverage_90": MetricSpec(
            "Coverage of the 90 % RUL interval (issued predictions)", "percent"
        ),
        "coverage_90_all": MetricSpec(
            "Coverage of the 90 % interval per history (undetected = 0)", "percent"
        ),
        "coverage_50": MetricSpec(
            "Coverage of the 50 % RUL interval (issued predictions)", "percent"
        ),
        "coverage_50_all": MetricSpec(
            "Coverage of the 50 % interval per history (undetected = 0)", "percent"
        ),
        "ph_mean_fh": MetricSpec("Mean prognostic horizon", "fh"),
        "undetected_histories": MetricSpec("Failing histories not detected before EoL", "plain"),
        "cra": MetricSpec("Cumulative relative accuracy CRA", "percent"),
        "ra_lambda_0.25": MetricSpec("RA at λ = 0.25", "percent"),
        "ra_lambda_0.5": MetricSpec("RA at λ = 0.5", "percent"),
        "ra_lambda_0.75": MetricSpec("RA at λ = 0.75", "percent"),
        "detection_rate": MetricSpec(
            "Share of failing histories detected before end of life", "percent"
        ),
        "prognostic_horizon_fh": MetricSpec("Prognostic horizon", "fh"),
        "mae_s": MetricSpec("Mean absolute RUL error", "s", higher_is_better=False),
        "mae_fh": MetricSpec("Mean absolute RUL error", "fh", higher_is_better=False),
        "n_histories": MetricSpec("Run-to-failure histories", "count"),
        "n_healthy_histories": MetricSpec("Healthy histories", "count"),
        "n_runs": MetricSpec("Runs", "count"),
    }
)
"""Labels and display kinds of known metric keys; unknown keys are inferred from the name."""

_UNIT_SUFFIXES: Final[tuple[tuple[str, str], ...]] = (
    ("_fh", "fh"),
    ("_s", "s"),
    ("_pa", "pa"),
    ("_m3s", "m3s"),
)
_FRACTION_KINDS: Final[frozenset[str]] = frozenset({"percent", "percent_critical"})


def _interval(ci: Any) -> tuple[float, float] | None:
    """``[lo, hi]`` of two finite numbers as a tuple, else None."""
    if not isinstance(ci, list | tuple) or len(ci) != 2:
        return None
    lo, hi = _as_number(ci[0]), _as_number(ci[1])
    return None if lo is None or hi is None else (lo, hi)


def metric_spec(key: str, value: Any = None) -> MetricSpec:
    """The display spec of a metric key: known keys from :data:`METRIC_SPECS`, else inferred.

    Inference follows the project's naming convention (units in names): ``*_fh`` flight hours,
    ``*_s`` seconds, ``*_pa`` pascals, ``*_m3s`` m^3/s; ``ra_*``, ``cra_*``, ``coverage*``,
    ``alpha_lambda*``, ``*_pass_rate``, ``*alarm_rate``, ``*_fraction`` and ``*_share`` are
    fractions shown as percentages; integers are counts.

    >>> metric_spec("prognostic_horizon_fh").kind
    'fh'
    >>> metric_spec("ra_lambda_0.5").kind
    'percent'
    """
    if key in METRIC_SPECS:
        return METRIC_SPECS[key]
    lower = key.lower()
    stem = key
    for suffix, _ in _UNIT_SUFFIXES:
        if lower.endswith(suffix) and len(key) > len(suffix):
            stem = key[: -len(suffix)]
            break
    label = stem.replace("_", " ")
    label = label[:1].upper() + label[1:]
    lower_is_better = lower.startswith(("mae", "rmse", "false")) or "error" in lower
    for suffix, kind in _UNIT_SUFFIXES:
        if lower.endswith(suffix):
            return MetricSpec(label, kind, higher_is_better=not lower_is_better)
    if (
        lower in ("ra", "cra")
        or lower.startswith(("ra_", "cra_", "coverage", "alpha_lambda"))
        or lower.endswith(("_pass_rate", "alarm_rate", "detection_rate", "_fraction", "_share"))
    ):
        return MetricSpec(label, "percent", higher_is_better=not lower_is_better)
    if isinstance(value, int) and not isinstance(value, bool):
        return MetricSpec(label, "count")
    return MetricSpec(label, "plain", higher_is_better=not lower_is_better)


def format_seconds(seconds: float) -> str:
    """A duration [s] for people: ``"0.42 s"``, ``"12.3 s"``, ``"2 min 05 s"``, ``"1 h 02 min"``.

    >>> format_seconds(125.0)
    '2 min 05 s'
    >>> format_seconds(3725.0)
    '1 h 02 min'
    """
    if not math.isfinite(seconds):
        return "—"
    if seconds < 1.0:
        return f"{seconds:.2f} s"
    if seconds < 60.0:
        return f"{seconds:.1f} s"
    if seconds < 3600.0:
        minutes, rest = divmod(round(seconds), 60)
        return f"{minutes} min {rest:02d} s"
    hours, rest = divmod(round(seconds / 60.0), 60)
    return f"{hours} h {rest:02d} min"


def _significant(value: float, digits: int = 3) -> str:
    if value == 0.0:
        return "0"
    magnitude = math.floor(math.log10(abs(value)))
    if -3 <= magnitude < 6:
        decimals = max(digits - 1 - magnitude, 0)
        return f"{value:,.{decimals}f}".replace(",", " ")
    return f"{value:.{digits - 1}e}"


def format_value(value: Any, kind: str) -> str:
    """Format a metric value with its unit and a sensible precision.

    Kinds: ``percent`` (fraction → ``"78.2 %"``), ``percent_critical`` (degradation φ/φ_crit →
    ``"35.0 % of critical"``), ``fh`` (flight hours → ``"875 FH"``), ``s`` (seconds, see
    :func:`format_seconds`), ``pa``, ``m3s``, ``count`` and ``plain`` (3 significant digits).
    ``None``, NaN and non-numbers are shown as ``"—"`` or as text.

    >>> format_value(0.782, "percent")
    '78.2 %'
    >>> format_value(0.3512, "percent_critical")
    '35.1 % of critical'
    >>> format_value(None, "percent")
    '—'
    """
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if not isinstance(value, int | float):
        return str(value)
    number = float(value)
    if not math.isfinite(number):
        return "—"
    if kind == "percent":
        return f"{100.0 * number:.1f} %"
    if kind == "percent_critical":
        return f"{100.0 * number:.1f} % of critical"
    if kind == "fh":
        return f"{number:,.0f} FH".replace(",", " ") if abs(number) >= 10 else f"{number:.2f} FH"
    if kind == "s":
        return format_seconds(number)
    if kind == "pa":
        return f"{_significant(number)} Pa"
    if kind == "m3s":
        return f"{_significant(number)} m³/s"
    if kind == "count":
        return f"{number:,.0f}".replace(",", " ")
    return _significant(number)


def format_interval(ci: Any, kind: str) -> str:
    """A 95 % interval ``[lo, hi]`` in the unit of its metric's value (unit left out), or ``""``.

    >>> format_interval([0.8412, 0.881], "percent"), format_interval(None, "percent")
    ('[84.1, 88.1]', '')
    """
    bounds = _interval(ci)
    if bounds is None:
        return ""
    if kind in _FRACTION_KINDS:
        ends = [f"{100.0 * b:.1f}" for b in bounds]
    elif kind == "fh":
        ends = [format_value(b, kind).removesuffix(" FH") for b in bounds]
    else:
        ends = [format_value(b, kind) for b in bounds]
    return f"[{ends[0]}, {ends[1]}]"


def format_with_interval(value: Any, ci: Any, kind: str) -> str:
    """``value [lo, hi]``: the value with its unit, then its interval.

    >>> format_with_interval(0.863, [0.8412, 0.881], "percent")
    '86.3 % [84.1, 88.1]'
    """
    text = format_value(value, kind)
    interval = format_interval(ci, kind)
    return f"{text} {interval}" if interval and text != "—" else text


def _as_number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    number = float(value)
    return number if math.isfinite(number) else None
