"""Intervals of the reported figures: the bootstrap, Clopper–Pearson, and the fleet summaries
that count undetected histories as α-λ failures and as uncovered."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pcm_phm.errors import InputError
from pcm_phm.evaluation.intervals import (
    bootstrap_ci,
    clopper_pearson,
    clopper_pearson_upper,
    units_for_upper_bound,
)
from pcm_phm.evaluation.summary import (
    BOOTSTRAP_STREAMS,
    detection_summary,
    prognosis_summary,
)


def test_bootstrap_same_seed_same_interval() -> None:
    x = np.random.default_rng(4).normal(0.85, 0.05, 40)
    assert bootstrap_ci(x, seed=7) == bootstrap_ci(x, seed=7)
    assert bootstrap_ci(x, seed=7) != bootstrap_ci(x, seed=8)
    median = lambda s: float(np.median(s))  # noqa: E731
    assert bootstrap_ci(list(x), median, seed=3) == bootstrap_ci(list(x), median, seed=3)


def test_bootstrap_interval_holds_the_estimate_of_a_symmetric_sample() -> None:
    x = np.concatenate([0.8 + np.linspace(0.01, 0.1, 15), 0.8 - np.linspace(0.01, 0.1, 15)])
    lo, hi = bootstrap_ci(x, seed=0)
    assert lo < 0.8 < hi
    assert hi - 0.8 == pytest.approx(0.8 - lo, abs=0.01)  # about symmetric too
    lo_m, hi_m = bootstrap_ci(list(x), lambda s: float(np.median(s)), seed=0)
    assert lo_m <= 0.8 <= hi_m


def test_bootstrap_covers_the_true_mean_about_95_percent_of_the_time() -> None:
    rng = np.random.default_rng(2024)
    mean, n, reps = 1.5, 40, 200
    hits = 0
    for k in range(reps):
        lo, hi = bootstrap_ci(rng.normal(mean, 0.3, n), n_boot=1000, seed=k)
        hits += lo <= mean <= hi
    assert 0.88 <= hits / reps <= 0.99


def test_bootstrap_ignores_nan_and_handles_empty_input() -> None:
    lo, hi = bootstrap_ci([0.5, float("nan"), 0.7, 0.6], seed=1)
    assert 0.5 <= lo <= hi <= 0.7
    assert all(np.isnan(bootstrap_ci([], seed=1)))
    with pytest.raises(InputError):
        bootstrap_ci([1.0, 2.0], n_boot=5)
    with pytest.raises(InputError):
        bootstrap_ci([1.0, 2.0], level=1.0)


@pytest.mark.parametrize(("k", "n"), [(0, 59), (0, 25), (1, 60), (3, 50), (25, 50), (50, 50)])
def test_clopper_pearson_matches_scipy_exact_interval(k: int, n: int) -> None:
    oracle = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    lo, hi = clopper_pearson(k, n)
    assert lo == pytest.approx(oracle.low, abs=1e-10)
    assert hi == pytest.approx(oracle.high, abs=1e-10)
    one_sided = stats.binomtest(k, n, alternative="greater").proportion_ci(0.95, "exact")
    assert clopper_pearson_upper(k, n) == pytest.approx(
        stats.binomtest(k, n, alternative="less").proportion_ci(0.95, "exact").high, abs=1e-10
    )
    assert one_sided.high == 1.0 and clopper_pearson_upper(k, n) <= hi


def test_zero_alarms_in_59_units_bound_the_rate_by_five_percent() -> None:
    assert clopper_pearson_upper(0, 59) == pytest.approx(0.0495, abs=5e-5)
    assert clopper_pearson_upper(0, 59) == pytest.approx(1 - 0.05 ** (1 / 59), rel=1e-9)
    assert clopper_pearson_upper(0, 58) > 0.05 >= clopper_pearson_upper(0, 59)
    assert units_for_upper_bound(0.05) == 59
    assert clopper_pearson_upper(0, 25) > 0.1  # the development fleet cannot show 5 %
    assert all(np.isnan(clopper_pearson(0, 0))) and np.isnan(clopper_pearson_upper(0, 0))
    with pytest.raises(InputError):
        clopper_pearson(5, 4)


# --------------------------------------------------------------------------------------------
# Fleet summaries: undetected histories count
# --------------------------------------------------------------------------------------------


def _per_history() -> pd.DataFrame:
    """Three failing histories (one detected in time, one after EoL, one never) and four
    healthy ones (one false alarm)."""
    nan = float("nan")
    return pd.DataFrame(
        {
            "history_id": [0, 1, 2, 3, 4, 5, 6],
            "healthy": [False, False, False, True, True, True, True],
            "detection_time_fh": [300.0, 1250.0, nan, nan, 40.0, nan, nan],
            "degradation_at_detection": [0.2, 1.04, nan, nan, 0.0, nan, nan],
            "eol_fh": [1000.0, 1200.0, 900.0, nan, nan, nan, nan],
        }
    )


def test_detection_summary_counts_late_and_missing_detections() -> None:
    s = detection_summary(_per_history(), seed=0)
    assert s["n_failing"] == 3 and s["n_detected"] == 1
    assert s["detection_rate"] == pytest.approx(1 / 3)
    assert s["detection_rate_ci"] == pytest.approx(list(clopper_pearson(1, 3)))
    assert s["undetected_histories"] == [1, 2]  # after EoL, and never
    assert s["n_healthy"] == 4 and s["n_false_alarms"] == 1
    assert s["false_alarm_rate"] == 0.25
    assert s["false_alarm_rate_ci"] == pytest.approx(list(clopper_pearson(1, 4)))
    assert s["false_alarm_rate_upper95"] == pytest.approx(clopper_pearson_upper(1, 4))
    # the median degradation at the first alarm is over the failing histories that alarm
    assert s["detection_degradation_median"] == pytest.approx(0.62)
    lo, hi = s["detection_degradation_median_ci"]
    assert 0.2 <= lo <= hi <= 1.04


def _predictions() -> tuple[list[dict[str, float]], pd.DataFrame]:
    """History 0: 4 predictions, 90 % interval covers 3 of them, α-λ passes; history 1: 2
    predictions, both covered, α-λ fails."""
    rows = []
    for hid, t, covered in [(0, 0, 1), (0, 1, 1), (0, 2, 1), (0, 3, 0), (1, 0, 1), (1, 1, 1)]:
        r = 100.0 - 10 * t
        lo, hi = (r - 5, r + 5) if covered else (r + 1, r + 5)
        rows.append(
            {"history_id": hid, "time_fh": 10.0 * t, "rul_true_fh": r, "rul_p05_fh": lo,
             "rul_p95_fh": hi, "rul_p25_fh": r + 1, "rul_p75_fh": r + 2}
        )  # fmt: skip
    per = [
        {"history_id": 0, "ra_mean": 0.9, "cra": 0.9, "ph_fh": 50.0, "convergence_fh": 1.0,
         "alpha_lambda_pass": True, "coverage_50": 0.0, "coverage_90": 0.75},
        {"history_id": 1, "ra_mean": 0.7, "cra": 0.7, "ph_fh": 30.0, "convergence_fh": 2.0,
         "alpha_lambda_pass": False, "coverage_50": 0.0, "coverage_90": 1.0},
    ]  # fmt: skip
    return per, pd.DataFrame(rows)


def test_undetected_history_fails_alpha_lambda_and_is_uncovered() -> None:
    per, pred = _predictions()
    s = prognosis_summary(per, pred, failing=[0, 1, 2], undetected=[2], seed=5)
    assert s["undetected_histories"] == [2] and s["unprognosed_histories"] == [2]
    assert s["n_histories_failing"] == 3 and s["n_histories_prognosed"] == 2
    # α-λ: 1 pass out of all 3 failing histories (the undetected one fails)
    assert s["alpha_lambda_pass_rate"] == pytest.approx(1 / 3)
    assert s["alpha_lambda_pass_rate_prognosed"] == pytest.approx(1 / 2)
    assert s["alpha_lambda_pass_rate_ci"] == pytest.approx(list(clopper_pearson(1, 3)))
    # pooled coverage over the issued predictions: 5 of 6
    assert s["coverage_90"] == pytest.approx(5 / 6)
    # per history over every failing history, the undetected one uncovered: (0.75 + 1 + 0) / 3
    assert s["coverage_90_all"] == pytest.approx(1.75 / 3)
    # RA over the prognosed histories, reported beside the count
    assert s["ra_mean"] == pytest.approx(0.8) and s["ph_mean_fh"] == pytest.approx(40.0)
    for key in ("ra_mean", "cra", "ph_mean_fh", "coverage_90", "coverage_90_all"):
        lo, hi = s[f"{key}_ci"]
        assert lo <= s[key] <= hi, key
    # resampling histories: the pooled coverage of a resample is 3/4, 5/6 or 1
    lo, hi = s["coverage_90_ci"]
    assert lo == pytest.approx(0.75) and hi == pytest.approx(1.0)
    # without the undetected history the same predictions score better
    full = prognosis_summary(per, pred, failing=[0, 1], seed=5)
    assert full["alpha_lambda_pass_rate"] == 0.5 and full["undetected_histories"] == []
    assert full["coverage_90_all"] > s["coverage_90_all"]


def test_summary_intervals_are_seeded_per_figure() -> None:
    per, pred = _predictions()
    a = prognosis_summary(per, pred, failing=[0, 1, 2], undetected=[2], seed=11)
    b = prognosis_summary(per, pred, failing=[0, 1, 2], undetected=[2], seed=11)
    assert a == b
    assert len(set(BOOTSTRAP_STREAMS)) == len(BOOTSTRAP_STREAMS)
    c = prognosis_summary(per, pred, failing=[0, 1, 2], undetected=[2], seed=12)
    assert c["ra_mean"] == a["ra_mean"]  # the figure itself does not depend on the seed


def test_no_failing_history_gives_no_interval() -> None:
    empty = pd.DataFrame(columns=["history_id", "rul_true_fh", "rul_p05_fh", "rul_p95_fh",
                                  "rul_p25_fh", "rul_p75_fh"])  # fmt: skip
    s = prognosis_summary([], empty, failing=[], seed=0)
    assert np.isnan(s["ra_mean"]) and s["ra_mean_ci"] is None
    assert np.isnan(s["alpha_lambda_pass_rate"]) and s["alpha_lambda_pass_rate_ci"] is None
