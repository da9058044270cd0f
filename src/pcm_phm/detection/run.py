"""Run a detector over the histories of a testing table and summarise it.

``run_detection(fs_features, test_features, feature, detector="ninety_ninety", **options)``
builds the healthy :class:`~pcm_phm.detection.baseline.Baseline` of ``feature`` from the FS
records at occlusion 0, runs the named detector (:data:`~pcm_phm.detection.detectors.DETECTORS`)
on each history's records in time order (``time_fh``, then ``window``), turns its fault condition
into an alarm flag (``persistence`` consecutive records, latched by default), and reports per
history the detection time [fh] and the degradation at detection.

Summary figures:

* ``false_alarm_rate`` -- share of the healthy histories that ever alarm [-];
* ``detection_degradation_median`` -- median over the faulty histories that alarm of the
  degradation (occlusion / phi_crit) at the first alarm [-];
* ``detection_rate`` -- share of the faulty histories that alarm before their end of life [-].

Intervals on these figures (Clopper–Pearson, bootstrap) are :func:`pcm_phm.evaluation.summary.
detection_summary`'s (evaluation sits downstream of detection).

Defaults, tuned on development testing databases of the study's design (``/tmp/db``: 20
run-to-failure and 10 healthy histories, one snapshot of 2 records every 10 fh; never on the
study's evaluation fleet), the reference ratio on the feature-selection database, and documented
with their trade-off:

* ``reference_records = "auto"``: a unit's own offset (parameter draw, viscosity-law error, sensor
  offsets) is 6x the within-unit scatter of ``F_co``; aligning the first snapshot of a new filter
  (2 records, occlusion 0) with the baseline median removes it. A longer reference is worse, not
  better: the blocking law is steepest at the start (degradation ~0.2 at 100 fh), so the median of
  the first 20 records (the former default) already sits at degradation ~0.1 and delays detection
  by as much. A one-snapshot reference is only as good as that snapshot, though: for a feature that
  moves a lot between operating conditions (the seed's ``F_AS``, whose LVDT flow misses a
  condition-dependent leakage) it shifts whole histories by a random amount and false alarms
  follow (30-50 % of healthy histories). "auto" therefore recentres only when the baseline's
  :meth:`~pcm_phm.detection.baseline.Baseline.reference_noise_ratio` (condition and record scatter
  of the FS healthy records over the detection margin ``x_90 - median``) is at most 0.5 (F_co 0.38,
  F_AS_leak 0.45, F_AS 1.16), else it applies the seed's rule unchanged.
* ``ninety_ninety``: ``window = 4`` records (two snapshots), ``persistence = 2``. Each added record
  of window or persistence delays detection by ~half a snapshot (about +0.015 degradation early in
  life); a window of 2 with persistence 1 raises the resampled false-alarm rate of ``F_co`` to 1 %.
* ``cusum``: ``k = 1``, ``h = 2`` (baseline standard deviations); ``ks``: ``window = 6``,
  ``alpha = 1e-3``. Lower ``h`` or higher ``alpha`` detect earlier and false-alarm more.

:data:`~pcm_phm.detection.detectors.SEED_NINETY_NINETY` holds the options of the seed's rule as
published (``window = 10``, ``persistence = 1``, ``reference_records = 0``).

Ten healthy histories resolve a false-alarm rate of 10 % only (0 alarms in n units bound it by
1 - 0.05^(1/n) at 95 %: 59 units for 5 %); :func:`resampled_false_alarm_rate`
reshuffles each healthy history's snapshots to probe the reference-snapshot and condition-sequence
luck that the ``<= 1 %`` goal is about.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from pcm_phm.detection.baseline import Baseline
from pcm_phm.detection.detectors import alarm_flags, get_detector, resolve_options
from pcm_phm.detection.plots import plot_detection
from pcm_phm.errors import InputError
from pcm_phm.features.definitions import FEATURES
from pcm_phm.reprs import short_repr


def _finite_or_none(x: Any) -> Any:
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


@dataclass(frozen=True)
class DetectionResult:
    """Detection over a testing table.

    Attributes
    ----------
    feature : str
        Feature name.
    detector : str
        Detector name.
    options : mapping
        The detector options used (defaults filled in).
    baseline : Baseline
        The healthy baseline.
    per_history : DataFrame
        One row per history: ``history_id``, ``healthy``, ``detection_time_fh`` [fh]
        (NaN if no alarm), ``degradation_at_detection`` [-], ``alarmed``, ``n_records``,
        ``eol_fh`` [fh].
    traces : mapping of int to DataFrame
        Per ``history_id`` a DataFrame with ``time_fh``, ``value`` (the feature),
        ``value_aligned`` (after :func:`recentre`, what the detector compares), ``confidence``
        [0-1], ``fault``, ``alarm``, ``degradation``.
    """

    __repr__ = short_repr

    feature: str
    detector: str
    options: Mapping[str, Any]
    baseline: Baseline
    per_history: pd.DataFrame
    traces: Mapping[int, pd.DataFrame] = field(default_factory=dict)

    @property
    def false_alarm_rate(self) -> float:
        """Share of healthy histories that ever alarm [-] (NaN without healthy histories)."""
        h = self.per_history[self.per_history["healthy"]]
        return float(h["alarmed"].mean()) if len(h) else float("nan")

    @property
    def detection_rate(self) -> float:
        """Share of faulty histories that alarm strictly before their end of life [-].

        A history alarmed at or after ``eol_fh`` is a miss; one without a known end of life
        (never reaching φ_crit) counts when it alarms. NaN without faulty histories.
        """
        f = self.per_history[~self.per_history["healthy"]]
        if not len(f):
            return float("nan")
        t = f["detection_time_fh"].to_numpy(dtype=float)
        eol = f["eol_fh"].to_numpy(dtype=float)
        return float(np.mean(np.isfinite(t) & (~np.isfinite(eol) | (t < eol))))

    @property
    def detection_degradation_median(self) -> float:
        """Median degradation at detection over the faulty histories that alarm [-]."""
        f = self.per_history[~self.per_history["healthy"] & self.per_history["alarmed"]]
        v = f["degradation_at_detection"].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        return float(np.median(v)) if v.size else float("nan")

    def to_pandas(self) -> pd.DataFrame:
        """The per-history table."""
        return self.per_history.copy()

    def to_json(self) -> dict[str, Any]:
        """JSON-ready summary: ``false_alarm_rate``, ``detection_degradation_median``,
        ``detection_rate``, the options, and ``histories`` (one entry per history); NaN -> null."""
        histories = [
            {k: _finite_or_none(v) for k, v in row.items()}
            for row in self.per_history.to_dict(orient="records")
        ]
        return {
            "feature": self.feature,
            "detector": self.detector,
            "options": {k: _finite_or_none(v) for k, v in self.options.items()},
            "baseline_n": self.baseline.n,
            "false_alarm_rate": _finite_or_none(self.false_alarm_rate),
            "detection_degradation_median": _finite_or_none(self.detection_degradation_median),
            "detection_rate": _finite_or_none(self.detection_rate),
            "n_histories": len(self.per_history),
            "histories": histories,
        }

    def plot(self, path: str, history_id: int | None = None, **kwargs: Any) -> None:
        """Fig.-3-like figure of one history (see :func:`pcm_phm.detection.plots.plot_detection`)."""
        plot_detection(self, path, history_id=history_id, **kwargs)


def recentre(values: np.ndarray, baseline: Baseline, reference_records: int) -> np.ndarray:
    """Shift a history so that the median of its first ``reference_records`` values (new filter)
    equals the baseline median; unchanged when ``reference_records`` is 0.

    >>> b = Baseline.from_samples("x", np.array([0.0, 1.0, 2.0]))
    >>> recentre(np.array([5.0, 7.0, 9.0, 20.0]), b, 3)
    array([-1.,  1.,  3., 14.])
    """
    x = np.asarray(values, dtype=float)
    if reference_records <= 0 or x.size == 0:
        return x
    return x - float(np.median(x[:reference_records])) + float(np.median(baseline.values))


AUTO_REFERENCE_RECORDS = 2
"""Reference length of ``reference_records = "auto"`` when it is used: one snapshot [records]
(the testing design's 2 records per snapshot; chosen on development testing DBs)."""
AUTO_REFERENCE_MAX_RATIO = 0.5
"""Largest :meth:`Baseline.reference_noise_ratio` for which "auto" recentres [-] (set between
the feature-selection DB's ratios of F_co, 0.38, and F_AS, 1.16; see the module docstring)."""


def reference_records_for(baseline: Baseline, options: Mapping[str, Any]) -> int:
    """The number of reference records ``options["reference_records"]`` means for ``baseline``.

    ``"auto"`` gives :data:`AUTO_REFERENCE_RECORDS` when the baseline's
    :meth:`~Baseline.reference_noise_ratio` (at ``baseline_quantile``, default 0.9) is at most
    :data:`AUTO_REFERENCE_MAX_RATIO`, else 0 (the seed's rule, no recentring).
    """
    value = options.get("reference_records", "auto")
    if value != "auto":
        return int(value)
    ratio = baseline.reference_noise_ratio(float(options.get("baseline_quantile", 0.9)))
    return AUTO_REFERENCE_RECORDS if ratio <= AUTO_REFERENCE_MAX_RATIO else 0


def detect_history(
    values: np.ndarray, baseline: Baseline, detector: str = "ninety_ninety", **options: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Confidence, fault condition and alarm flag of one history's feature values (time order)."""
    spec = get_detector(detector)
    opts = resolve_options(spec, options)
    x = recentre(np.asarray(values, dtype=float), baseline, reference_records_for(baseline, opts))
    conf, fault = spec.fn(x, baseline, opts)
    alarm = alarm_flags(fault, int(opts["persistence"]), bool(opts["latch"]))
    return conf, fault, alarm


def run_detection(
    fs_features: pd.DataFrame,
    test_features: pd.DataFrame,
    feature: str,
    detector: str = "ninety_ninety",
    **options: Any,
) -> DetectionResult:
    """Detect the clogging on every history of ``test_features`` with ``feature``.

    ``fs_features``: FS table with ``occlusion`` and the feature column (baseline at occlusion 0).
    ``test_features``: testing table with ``history_id``, ``time_fh``, the feature column and,
    when known, ``healthy``, ``degradation``, ``window``, ``eol_fh``.
    ``options``: detector options (see :data:`~pcm_phm.detection.detectors.DETECTORS`) and the
    common ``persistence`` and ``latch``; unknown names raise :class:`InputError`.
    """
    spec = get_detector(detector)
    opts = resolve_options(spec, options)
    for name, df in (("fs_features", fs_features), ("test_features", test_features)):
        if feature not in df.columns:
            raise InputError(
                "feature", feature, f"a feature column of {name}: {sorted(df.columns)}"
            )
    for col in ("history_id", "time_fh"):
        if col not in test_features.columns:
            raise InputError("test_features", f"no '{col}' column", "a testing table")
    direction = FEATURES[feature].direction if feature in FEATURES else 1
    fs = fs_features
    if direction < 0:
        fs = fs_features.assign(**{feature: -fs_features[feature]})
    baseline = Baseline.from_fs(fs, feature)
    opts["reference_records_used"] = reference_records_for(baseline, opts)

    run_opts = {k: v for k, v in opts.items() if k != "reference_records_used"}
    sort_cols = ["history_id", "time_fh"] + (
        ["window"] if "window" in test_features.columns else []
    )
    test = test_features.sort_values(sort_cols, kind="stable")
    rows = []
    traces: dict[int, pd.DataFrame] = {}
    for hid_key, g in test.groupby("history_id", sort=True):
        hid = int(np.asarray(hid_key).item())
        x = direction * g[feature].to_numpy(dtype=float)
        ok = np.isfinite(x)
        g = g[ok]
        x = x[ok]
        t = g["time_fh"].to_numpy(dtype=float)
        deg = (
            g["degradation"].to_numpy(dtype=float)
            if "degradation" in g.columns
            else np.full(x.size, np.nan)
        )
        conf, fault, alarm = detect_history(x, baseline, spec.name, **run_opts)
        first = int(np.argmax(alarm)) if alarm.any() else -1
        healthy = bool(g["healthy"].iloc[0]) if "healthy" in g.columns and len(g) else False
        eol = float(g["eol_fh"].iloc[0]) if "eol_fh" in g.columns and len(g) else float("nan")
        rows.append(
            {
                "history_id": hid,
                "healthy": healthy,
                "detection_time_fh": float(t[first]) if first >= 0 else float("nan"),
                "degradation_at_detection": float(deg[first]) if first >= 0 else float("nan"),
                "alarmed": first >= 0,
                "n_records": int(x.size),
                "eol_fh": eol,
            }
        )
        traces[hid] = pd.DataFrame(
            {
                "time_fh": t,
                "value": direction * x,
                "value_aligned": direction
                * recentre(x, baseline, int(opts["reference_records_used"])),
                "confidence": conf,
                "fault": fault,
                "alarm": alarm,
                "degradation": deg,
            }
        )
    per_history = pd.DataFrame(
        rows,
        columns=[
            "history_id",
            "healthy",
            "detection_time_fh",
            "degradation_at_detection",
            "alarmed",
            "n_records",
            "eol_fh",
        ],
    )
    per_history["healthy"] = per_history["healthy"].astype(bool)
    per_history["alarmed"] = per_history["alarmed"].astype(bool)
    return DetectionResult(feature, spec.name, opts, baseline, per_history, traces)


def resampled_false_alarm_rate(
    fs_features: pd.DataFrame,
    test_features: pd.DataFrame,
    feature: str,
    detector: str = "ninety_ninety",
    *,
    n_resamples: int = 20,
    seed: int | np.random.Generator = 0,
    **options: Any,
) -> float:
    """False-alarm probability of a healthy unit estimated by reshuffling its snapshots [-].

    Each healthy history's snapshots (records sharing a ``time_fh``, kept together in window
    order) are put in ``n_resamples`` random orders and the detector is run on each pseudo-history;
    the result is the share of pseudo-histories that alarm. It probes what a handful of healthy
    histories cannot: the chance that the reference snapshot (the first one) falls in an
    unfavourable operating condition, and that later conditions line up into a false alarm. It does
    not add units: the unit-to-unit scatter is that of the healthy histories present. Resolution
    ``1 / (n_healthy n_resamples)``; NaN without healthy histories.
    """
    if int(n_resamples) != n_resamples or n_resamples < 1:
        raise InputError("n_resamples", n_resamples, "an integer >= 1")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    spec = get_detector(detector)
    opts = resolve_options(spec, options)
    if "healthy" not in test_features.columns:
        raise InputError("test_features", "no 'healthy' column", "a testing table")
    for name, df in (("fs_features", fs_features), ("test_features", test_features)):
        if feature not in df.columns:
            raise InputError("feature", feature, f"a feature column of {name}")
    direction = FEATURES[feature].direction if feature in FEATURES else 1
    fs = fs_features if direction > 0 else fs_features.assign(**{feature: -fs_features[feature]})
    baseline = Baseline.from_fs(fs, feature)
    healthy = test_features[test_features["healthy"].astype(bool)]
    sort_cols = ["history_id", "time_fh"] + (["window"] if "window" in healthy.columns else [])
    healthy = healthy.sort_values(sort_cols, kind="stable")
    n = alarms = 0
    for _, g in healthy.groupby("history_id", sort=True):
        x = direction * g[feature].to_numpy(dtype=float)
        ok = np.isfinite(x)
        snap = g["time_fh"].to_numpy(dtype=float)[ok]
        x = x[ok]
        if x.size == 0:
            continue
        starts = np.flatnonzero(np.r_[True, snap[1:] != snap[:-1]])
        pieces = np.split(x, starts[1:])
        for _ in range(int(n_resamples)):
            order = rng.permutation(len(pieces))
            _, _, alarm = detect_history(
                np.concatenate([pieces[i] for i in order]), baseline, spec.name, **opts
            )
            alarms += int(alarm.any())
            n += 1
    return alarms / n if n else float("nan")
