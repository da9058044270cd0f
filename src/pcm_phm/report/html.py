"""The HTML report of a study folder.

:func:`render_report` reads a study folder only (layout in ``docs/architecture.md``, "Study
folder") and writes ``DIR/report.html`` atomically:

* ``metrics.json`` (required): ``features`` → ``F_co`` / ``F_AS`` (the evaluation fleet, the
  headline) with at least ``ra_mean``, ``detection_degradation_median``, ``false_alarm_rate``,
  ``alpha_lambda_pass_rate`` and ``coverage_90`` (all dimensionless fractions, e.g. ``0.782`` for
  78.2 %; ``null`` when not available) plus any further keys; a key ``<metric>_ci`` holds the
  metric's 95 % interval ``[lo, hi]`` and is shown as ``value [lo, hi]``; optional
  ``development`` → ``features`` (the development fleet, same keys) and ``fleets`` →
  ``evaluation`` / ``development`` (``seed``, ``histories``, ``healthy_histories``, ``database``);
  ``timings_s`` → stage → [s]; ``config``; ``versions`` (package → version); optional
  ``phme20`` (see :func:`phme20_tables`).
* ``ranking.json`` (optional): a list of objects with ``feature``, ``monotonicity``,
  ``trendability``, ``prognosability``, ``fisher``, ``snr``, ``spearman_occlusion``,
  ``robustness`` and ``score`` (extra keys are shown too).
* ``maintenance.json``, ``sensor_study.json``, ``temperature_envelope.json`` and ``faults.json``
  (optional): their sections (:mod:`pcm_phm.report.maintenance`, :mod:`pcm_phm.report.sensors`,
  :mod:`pcm_phm.report.faults`), shown only when the file exists.
* ``figures/*.png``: the file names are :data:`REPORT_FIGURES`; stages save their figures under
  these names. A missing figure is listed as missing, never a broken ``<img>``.

Metric definitions follow Saxena et al., "Metrics for offline evaluation of prognostic
performance", IJPHM 1 (2010): relative accuracy RA = 1 - |r* - r̂|/r*, α-λ accuracy and interval
coverage. The reference values are the seed paper's (RA 78.2 % with F_co, 75.1 % with F_AS,
detection below 40 % of the critical degradation); the goals are issues 6 and 9's, checked on the
evaluation fleet.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final
from urllib.parse import quote

import jinja2

from pcm_phm.errors import InputError
from pcm_phm.io import write_text_atomic

FEATURES: Final[tuple[str, ...]] = ("F_co", "F_AS")
"""The two features the study runs detection and prognosis with (seed §6)."""

REQUIRED_FEATURE_KEYS: Final[tuple[str, ...]] = (
    "ra_lambda",
    "ra_mean",
    "detection_degradation_median",
    "false_alarm_rate",
    "alpha_lambda_pass_rate",
    "coverage_90",
)
"""Keys every ``metrics.json`` → ``features.<name>`` object must hold (value may be null)."""

RESULT_KEYS: Final[tuple[str, ...]] = (
    "ra_lambda",
    "ra_mean_0.9",
    "ra_mean",
    "detection_degradation_median",
    "detection_rate",
    "false_alarm_rate",
    "false_alarm_rate_upper95",
    "alpha_lambda_pass_rate",
    "coverage_90",
    "coverage_90_all",
)
"""Rows of the results table (fleet figures beside the paper and the goals), in order."""

CI_SUFFIX: Final[str] = "_ci"
"""``<metric>_ci`` holds the 95 % interval ``[lo, hi]`` of ``<metric>``."""

REPORT_FIGURES: Final[Mapping[str, str]] = MappingProxyType(
    {
        # physics stage: HP-filter dP versus flow at several temperatures/occlusions (paper Fig. 2)
        "filter_curve": "filter_curve.png",
        # detection stage (paper Fig. 3 top and bottom): baseline vs running distributions;
        # confidence trace, alarm flag and degradation versus flight hours
        "detection_F_co": "detection_F_co.png",
        "detection_F_AS": "detection_F_AS.png",
        # prognosis stage (paper Fig. 3): estimated degradation, projections, RUL distribution
        "prognosis_F_co": "prognosis_F_co.png",
        "prognosis_F_AS": "prognosis_F_AS.png",
        # evaluation stage: RA versus time, alpha-lambda plot
        "ra_F_co": "ra_time_F_co.png",
        "ra_F_AS": "ra_time_F_AS.png",
        "alpha_lambda_F_co": "alpha_lambda_F_co.png",
        "alpha_lambda_F_AS": "alpha_lambda_F_AS.png",
        # records stage: PHME20 real-data validation
        "phme20": "phme20.png",
        # maintenance stage: risk versus cost of the replacement policies (evaluation fleet)
        "maintenance": "maintenance_risk_cost.png",
        # sensor study: detection point and RA per filter dP sensor class (development fleet)
        "sensor_study": "sensor_study.png",
        # the features versus oil temperature at fixed occlusion, cold start to hot day
        "temperature_envelope": "features_vs_temperature.png",
        # fault study (issue 11, optional): false-alarm matrix and isolation confusion matrix
        "fault_false_alarms": "fault_false_alarms.png",
        "fault_confusion": "fault_confusion.png",
        # report stage itself (pcm_phm.report.figures), made from metrics.json / ranking.json
        "results_vs_paper": "report_results_vs_paper.png",
        # the method beside every baseline, RA at the λ points (pcm_phm.report.baselines)
        "baselines": "report_baselines.png",
        "ranking_scores": "report_ranking_scores.png",
    }
)
"""Figure key → file name under ``DIR/figures/``. Stages save their PNGs under these names."""

FIGURES_DIRNAME: Final[str] = "figures"
REPORT_FILENAME: Final[str] = "report.html"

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

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------------------------
# Goals and the paper's reference values
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Goal:
    """An acceptance bound on a dimensionless metric [-]: ``lower ≤ value ≤ upper``.

    ``strict_upper`` makes the upper bound exclusive (``value < upper``); ``ci_lower`` also
    asks the lower end of the metric's 95 % interval to reach it (checked when the interval is
    known).
    """

    lower: float | None = None
    upper: float | None = None
    strict_upper: bool = False
    ci_lower: float | None = None

    def check(self, value: float | None, ci: Any = None) -> bool | None:
        """True when ``value`` (and ``ci``'s lower end) meet the goal, False when not, None when
        ``value`` is unavailable."""
        if value is None or not math.isfinite(value):
            return None
        if self.lower is not None and value < self.lower:
            return False
        lo = _interval(ci)
        if self.ci_lower is not None and lo is not None and lo[0] < self.ci_lower:
            return False
        if self.upper is not None:
            return value < self.upper if self.strict_upper else value <= self.upper
        return True

    @property
    def text(self) -> str:
        """The goal in words, percentages, e.g. ``"≥ 85 %"`` or ``"85–95 %"``."""
        ci = f", lower end ≥ {_pct_bound(self.ci_lower)} %" if self.ci_lower is not None else ""
        if self.lower is not None and self.upper is not None:
            return f"{_pct_bound(self.lower)}–{_pct_bound(self.upper)} %"
        if self.lower is not None:
            return f"≥ {_pct_bound(self.lower)} %{ci}"
        if self.upper is not None:
            return f"{'<' if self.strict_upper else '≤'} {_pct_bound(self.upper)} %"
        return "—"


def _pct_bound(fraction: float) -> str:
    return f"{100.0 * fraction:g}"


def _interval(ci: Any) -> tuple[float, float] | None:
    """``[lo, hi]`` of two finite numbers as a tuple, else None."""
    if not isinstance(ci, list | tuple) or len(ci) != 2:
        return None
    lo, hi = _as_number(ci[0]), _as_number(ci[1])
    return None if lo is None or hi is None else (lo, hi)


GOALS: Final[Mapping[str, Mapping[str, Goal]]] = MappingProxyType(
    {
        "F_co": MappingProxyType(
            {
                "ra_lambda": Goal(lower=0.92, ci_lower=0.88),
                "detection_degradation_median": Goal(upper=0.30, strict_upper=True),
                "false_alarm_rate_upper95": Goal(upper=0.05),
                "alpha_lambda_pass_rate": Goal(lower=0.90),
                "coverage_90": Goal(lower=0.85, upper=0.95),
            }
        ),
        "F_AS": MappingProxyType(
            {
                "ra_lambda": Goal(lower=0.92, ci_lower=0.88),
                "detection_degradation_median": Goal(upper=0.30, strict_upper=True),
                "false_alarm_rate_upper95": Goal(upper=0.05),
                "alpha_lambda_pass_rate": Goal(lower=0.90),
                "coverage_90": Goal(lower=0.85, upper=0.95),
            }
        ),
    }
)
"""Goals on the evaluation fleet per feature and metric (fractions [-]): RA at the λ points ≥ 92 %
with the interval's lower end ≥ 88 % (the headline since issue 22; the mean over every
prediction, ``ra_mean``, is unbounded below as r* → 0 and is shown without a goal), detection
below 30 % of critical, the false-alarm rate's one-sided 95 % upper bound ≤ 5 % (a rate ≤ 1 %
needs ≥ 299 alarm-free healthy units to be shown at all), α-λ ≥ 90 %, 90 % coverage in
85-95 %."""


@dataclass(frozen=True)
class PaperValue:
    """A value the seed paper reports: a number (``value``) or a bound (``upper``) [-]."""

    text: str
    value: float | None = None
    upper: float | None = None

    def compare(self, run_value: float | None, higher_is_better: bool) -> bool | None:
        """True when this run is at least as good as the paper (None if not comparable)."""
        if run_value is None or not math.isfinite(run_value):
            return None
        if self.value is not None:
            return run_value >= self.value if higher_is_better else run_value <= self.value
        if self.upper is not None:
            return run_value < self.upper
        return None


PAPER_REFERENCE: Final[Mapping[str, Mapping[str, PaperValue]]] = MappingProxyType(
    {
        "F_co": MappingProxyType(
            {
                "ra_mean": PaperValue("78.2 %", value=0.782),
                "detection_degradation_median": PaperValue("< 40 % of critical", upper=0.40),
            }
        ),
        "F_AS": MappingProxyType(
            {
                "ra_mean": PaperValue("75.1 %", value=0.751),
                "detection_degradation_median": PaperValue("< 40 % of critical", upper=0.40),
            }
        ),
    }
)
"""Seed paper §7–8: average RA 78.2 % (F_co) and 75.1 % (F_AS); detection below 40 % of critical."""

PHME20_RA_GOAL: Final[Goal] = Goal(lower=0.92)
"""Issue 22: RA at the λ points ≥ 92 % on the PHME20 validation runs, and above every baseline
at every λ."""


# --------------------------------------------------------------------------------------------
# Metric labels and number formatting
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# Reading the study folder
# --------------------------------------------------------------------------------------------


def _read_json(path: Path, field: str) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(field, str(path), f"a readable file ({exc.strerror})") from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(
            field, str(path), f"valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
        ) from exc


def _validate_features(
    metrics: Mapping[str, Any], where: str = "metrics.json:features"
) -> dict[str, dict[str, Any]]:
    features = metrics.get("features")
    if not isinstance(features, Mapping):
        raise InputError(where, features, "an object with F_co and F_AS summaries")
    out: dict[str, dict[str, Any]] = {}
    for name in FEATURES:
        summary = features.get(name)
        if not isinstance(summary, Mapping):
            raise InputError(f"{where}.{name}", summary, "an object of metrics")
        for key in REQUIRED_FEATURE_KEYS:
            field = f"{where}.{name}.{key}"
            if key not in summary:
                raise InputError(field, "<missing>", "a number (fraction) or null")
            value = summary[key]
            if value is not None and _as_number(value) is None and not _is_nan(value):
                raise InputError(field, value, "a number (fraction) or null")
        for key, value in summary.items():
            number = _as_number(value)
            if number is None:
                continue
            known = METRIC_SPECS.get(key)
            if known is None or known.kind != "percent" or key.startswith(("ra", "cra")):
                continue
            if not 0.0 <= number <= 1.0:  # rates and coverages are fractions, not percentages
                raise InputError(f"{where}.{name}.{key}", value, "a fraction in [0, 1]")
        for key in ("ra_lambda", "ra_mean"):
            ra = _as_number(summary.get(key))
            if ra is not None and ra > 1.0:
                raise InputError(f"{where}.{name}.{key}", ra, "a fraction ≤ 1 (RA = 1 - |Δr|/r*)")
        out[name] = dict(summary)
    return out


def _is_nan(value: Any) -> bool:
    return isinstance(value, float) and math.isnan(value)


def _validate_ranking(ranking: Any) -> list[dict[str, Any]]:
    if not isinstance(ranking, list) or not all(isinstance(r, Mapping) for r in ranking):
        raise InputError("ranking.json", type(ranking).__name__, "a JSON list of objects")
    for i, row in enumerate(ranking):
        if "feature" not in row:
            raise InputError(f"ranking.json[{i}].feature", "<missing>", "a feature name")
    return [dict(r) for r in ranking]


@dataclass(frozen=True)
class FigureRef:
    """One report figure: ``key`` of :data:`REPORT_FIGURES`, relative ``src``, presence, size."""

    key: str
    filename: str
    caption: str
    present: bool
    width_px: int | None = None
    height_px: int | None = None

    @property
    def src(self) -> str:
        """URL of the PNG relative to ``report.html``."""
        return f"{FIGURES_DIRNAME}/{quote(self.filename)}"


def png_size(path: Path) -> tuple[int, int] | None:
    """(width, height) [px] of a PNG file from its IHDR chunk; None if not a readable PNG."""
    try:
        with path.open("rb") as handle:
            head = handle.read(24)
    except OSError:
        return None
    if len(head) < 24 or head[:8] != _PNG_SIGNATURE or head[12:16] != b"IHDR":
        return None
    width = int.from_bytes(head[16:20], "big")
    height = int.from_bytes(head[20:24], "big")
    if width == 0 or height == 0:
        return None
    return width, height


_CAPTIONS: Final[Mapping[str, str]] = MappingProxyType(
    {
        "filter_curve": "HP-filter ΔP versus flow at several oil temperatures and occlusions "
        "(paper Fig. 2).",
        "detection": "Fault detection with {f}: healthy baseline, running distributions at "
        "detection and later (top); confidence, alarm flag and degradation growth versus flight "
        "hours (bottom) — paper Fig. 3.",
        "prognosis": "Prognosis with {f}: estimated degradation with its projections, the "
        "hazard zone and the RUL distribution — paper Fig. 3.",
        "ra": "Relative accuracy RA = 1 − |r* − r̂|/r* of the RUL predictions versus time, {f}.",
        "alpha_lambda": "α-λ plot, {f}: predicted RUL with its interval against the true RUL "
        "and the ±α cone.",
        "phme20": "PHME20 held-out validation runs: causal predictions of the particle filter "
        "(median and 90 % band) beside the exponential-extrapolation and Bayesian-similarity "
        "baselines.",
        "maintenance": "Replacement policies on the evaluation fleet: in-flight clogging events "
        "per 10⁵ fh against cost per flight hour, every sweep point with its 95 % intervals; "
        "the Pareto front of the policies one can fly (oracles excluded) ringed.",
        "sensor_study": "Degradation at detection and RUL relative accuracy against the accuracy "
        "class of the filter ΔP sensor, development fleet, 95 % intervals.",
        "temperature_envelope": "The features versus oil temperature at fixed degradation (nominal "
        "PCM, mean and range over the records), the validity window shaded.",
        "fault_false_alarms": "Filter alarms of healthy filters under each other fault: the "
        "false-alarm rate per fault and feature (colour) with the alarming histories out of the "
        "histories (text), fault present from the onset on.",
        "fault_confusion": "Fault isolation on the held-out fault fleet: true component against "
        "the isolated one (counts; colour = share of the true component's detected histories), "
        "with the accuracy and its 95 % interval.",
        "results_vs_paper": "This run against the paper and the goals.",
        "baselines": "RA at the λ points (mean of λ 0.25, 0.5, 0.75) with its 95 % interval: the "
        "particle filter (blue) beside every baseline on the same predictions; dashed: the 92 % "
        "goal.",
        "ranking_scores": "Combined ranking score per candidate feature.",
    }
)


def _caption(key: str) -> str:
    for feature in FEATURES:
        suffix = f"_{feature}"
        if key.endswith(suffix):
            return _CAPTIONS[key[: -len(suffix)]].format(f=feature)
    return _CAPTIONS[key]


def collect_figures(study_dir: Path, keys: Iterable[str] | None = None) -> dict[str, FigureRef]:
    """Look up the report's figures under ``study_dir/figures``; absent or non-PNG = missing."""
    figures_dir = study_dir / FIGURES_DIRNAME
    out: dict[str, FigureRef] = {}
    for key in REPORT_FIGURES if keys is None else keys:
        filename = REPORT_FIGURES[key]
        size = png_size(figures_dir / filename)
        out[key] = FigureRef(
            key=key,
            filename=filename,
            caption=_caption(key),
            present=size is not None,
            width_px=size[0] if size else None,
            height_px=size[1] if size else None,
        )
    return out


# --------------------------------------------------------------------------------------------
# Tables for the template
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------------------------


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("pcm_phm.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )


def load_study(study_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and validate a study folder; returns the template context of the report.

    Raises :class:`~pcm_phm.errors.InputError` when ``study_dir`` is not a folder, when
    ``metrics.json`` is missing or malformed, or when ``ranking.json`` is malformed.
    """
    root = Path(study_dir)
    if not root.is_dir():
        raise InputError("study_dir", str(root), "an existing study folder")
    metrics_path = root / "metrics.json"
    if not metrics_path.is_file():
        raise InputError(
            "metrics.json",
            str(metrics_path),
            "a study folder holding metrics.json (run `pcm-phm study --out DIR` first)",
        )
    metrics = _read_json(metrics_path, "metrics.json")
    if not isinstance(metrics, Mapping):
        raise InputError("metrics.json", type(metrics).__name__, "a JSON object")
    features = _validate_features(metrics)
    dev_block = metrics.get("development")
    development = (
        _validate_features(dev_block, "metrics.json:development.features")
        if isinstance(dev_block, Mapping) and "features" in dev_block
        else None
    )

    ranking_path = root / "ranking.json"
    ranking = (
        _validate_ranking(_read_json(ranking_path, "ranking.json"))
        if ranking_path.is_file()
        else None
    )

    phme20 = metrics.get("phme20")
    phme20_source = "metrics.json"
    if phme20 is None and (root / "phme20.json").is_file():
        phme20 = _read_json(root / "phme20.json", "phme20.json")
        phme20_source = "phme20.json"
    phme20_present = isinstance(phme20, Mapping) and bool(phme20)

    from pcm_phm.report.baselines import baselines_context
    from pcm_phm.report.faults import fault_context
    from pcm_phm.report.maintenance import maintenance_context
    from pcm_phm.report.sensors import envelope_context, sensor_context

    maintenance = maintenance_context(root)
    sensors = sensor_context(root)
    envelope = envelope_context(root)
    faults = fault_context(root)
    baselines = baselines_context(metrics)
    optional = {"phme20": phme20_present, "baselines": baselines is not None, "maintenance": maintenance is not None,
                "sensor_study": sensors is not None,
                "temperature_envelope": envelope is not None,
                "fault_false_alarms": faults is not None and bool(faults["rows"]),
                "fault_confusion": faults is not None and faults["isolation"] is not None,
                }  # fmt: skip
    keys = [k for k in REPORT_FIGURES if optional.get(k, True)]
    figures = collect_figures(root, keys)
    ranking_columns, ranking_table = ranking_rows(ranking) if ranking else ([], [])
    timings, total_time = timing_rows(metrics.get("timings_s"))
    config = metrics.get("config")
    versions = metrics.get("versions")
    quick = bool(
        metrics.get("quick") or (isinstance(config, Mapping) and config.get("quick") is True)
    )
    return {
        "title": str(metrics.get("title") or "pcm-phm study report"),
        "study_name": root.resolve().name,
        "created": metrics.get("created_utc") or metrics.get("created"),
        "quick": quick,
        "synthetic": bool(metrics.get("synthetic")),
        "features": FEATURES,
        "cards": headline_cards(features),
        "goals": goal_summary(features),
        "results": results_rows(features, development),
        "extra_metrics": extra_metric_rows(features, development),
        "development_present": development is not None,
        "fleet_notes": fleet_notes(metrics),
        "figures": figures,
        "missing_figures": [f for f in figures.values() if not f.present],
        "ranking_present": ranking is not None,
        "ranking_columns": [c.replace("_", " ") for c in ranking_columns],
        "ranking_rows": ranking_table,
        "phme20_present": phme20_present,
        "phme20_source": phme20_source,
        "phme20_tables": phme20_tables(phme20) if phme20_present else [],
        "maintenance": maintenance,
        "baselines": baselines,
        "sensors": sensors,
        "envelope": envelope,
        "faults": faults,
        "timings": timings,
        "total_time": total_time,
        "config_rows": flatten_config(config),
        "versions": sorted((str(k), str(v)) for k, v in versions.items())
        if isinstance(versions, Mapping)
        else [],
    }


def render_html(context: Mapping[str, Any]) -> str:
    """The report page for a context from :func:`load_study` (jinja2, autoescaped)."""
    return _environment().get_template("report.html.j2").render(**context)


def render_report(study_dir: str | os.PathLike[str], *, own_figures: bool = True) -> Path:
    """Write ``study_dir/report.html`` from the study folder and return its path.

    With ``own_figures`` the report's own figures (:mod:`pcm_phm.report.figures`: this run
    against the paper, ranking scores) are first (re)made from ``metrics.json`` and
    ``ranking.json`` into ``study_dir/figures``. Figures are referenced by relative path, so the
    folder can be moved or zipped as a whole.
    """
    root = Path(study_dir)
    context = load_study(root)  # validates before anything is written
    if own_figures:
        from pcm_phm.report.figures import make_report_figures

        make_report_figures(root)
        context = load_study(root)
    out = root / REPORT_FILENAME
    write_text_atomic(out, render_html(context))
    return out
