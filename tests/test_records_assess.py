"""Recorded-data assessment: a synthetic run with known exponential dP growth, the CLI output,
the 90/90 detector and the exponential baseline."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pcm_phm.api import assess_columns
from pcm_phm.cli import main
from pcm_phm.prognosis import isotonic
from pcm_phm.prognosis.baselines import exponential_rul, fit_exponential
from pcm_phm.records.assess import AssessConfig, assess_run
from pcm_phm.records.hi_model import block_means
from pcm_phm.records.readers import RecordedRun

DP0_PA = 0.5e5
FAIL_PA = 5.0e5
EOL_S = 250.0
RATE = np.log(FAIL_PA / DP0_PA) / EOL_S  # dP = dP0 exp(RATE t) reaches FAIL_PA at EOL_S


def _synthetic(seed: int = 3, noise: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 300.0, 0.1)
    dp = DP0_PA * np.exp(RATE * t) * (1.0 + noise * rng.standard_normal(t.size))
    return t, dp


def test_rul_median_converges_to_truth_on_exponential_growth() -> None:
    t, dp = _synthetic()
    res = assess_run(
        RecordedRun("syn", t, dp), FAIL_PA, None, AssessConfig(n_particles=500, predict_every=5.0)
    )
    det = res.detection_time
    assert 0 < det < 0.5 * EOL_S  # the growth is detected early
    assert np.all(np.isnan(res.rul_median[~res.alarm]))  # RUL empty before detection
    sel = res.alarm & (res.time < EOL_S - 20) & (res.time > det + 30)
    true = EOL_S - res.time[sel]
    err = np.abs(res.rul_median[sel] - true) / true
    late = res.time[sel] >= 150
    assert np.all(err[late] < 0.15)
    assert err[late].mean() < err[~late].mean() + 0.05
    # the 90 % interval holds the truth at most late predictions
    inside = (res.rul_p05[sel] <= true) & (true <= res.rul_p95[sel])
    assert inside[late].mean() >= 0.8
    assert np.all(res.rul_p05[sel] <= res.rul_median[sel])


def test_cli_assess_writes_one_csv_with_run_column(tmp_path: Path) -> None:
    files = []
    for seed in (1, 2):
        t, dp = _synthetic(seed)
        f = tmp_path / f"run{seed}.parquet"
        pd.DataFrame({"time_s": t, "dp_bar": dp / 1e5}).to_parquet(f)
        files.append(str(f))
    out = tmp_path / "out.csv"
    rc = main(
        [
            "assess",
            *files,
            "--time-col",
            "time_s",
            "--dp-col",
            "dp_bar",
            "--dp-unit",
            "bar",
            "--failure-dp",
            "5",
            "--out",
            str(out),
            "--particles",
            "200",
            "--predict-every",
            "10",
        ]
    )
    assert rc == 0
    df = pd.read_csv(out)
    assert list(df.columns) == list(assess_columns("s"))
    assert set(df["run"]) == {"run1", "run2"}
    last = df[df["run"] == "run1"].iloc[-12]  # ~ 120 s before the end, after detection
    assert bool(last["alarm"])
    true = EOL_S - last["time_s"]
    assert abs(last["rul_median_s"] - true) < 0.25 * true + 10
    assert df.loc[~df["alarm"], "rul_median_s"].isna().all()


def test_block_means_skip_pump_off_samples() -> None:
    t = np.arange(20.0)
    dp = np.where(t < 5, 100.0, 1.0)
    flow = np.where(t < 5, 0.0, 10.0)
    b = block_means(t, dp, 10.0, flow, reference_flow=10.0)
    assert b.dp_pa.tolist() == [1.0, 1.0]
    assert b.time.tolist() == [10.0, 20.0]  # stamped at the end of each block


def test_isotonic_is_monotone_and_least_squares() -> None:
    y = np.array([3.0, 1.0, 2.0, 5.0, 4.0])
    fit = isotonic(y)
    assert np.all(np.diff(fit) >= 0)
    assert fit.tolist() == [2.0, 2.0, 2.0, 4.5, 4.5]


def test_exponential_baseline_exact_on_noise_free_data() -> None:
    t = np.arange(0.0, 100.0, 1.0)
    z = 1.0 + 0.5 * np.exp(0.03 * t)
    a, b, c = fit_exponential(t, z, 100.0, n_grid=2000)
    assert c == pytest.approx(0.03, rel=0.01)
    rul = exponential_rul(t, z, 99.0, failure=40.0, horizon=1e4)
    true = np.log((40.0 - 1.0) / 0.5) / 0.03 - 99.0
    assert rul == pytest.approx(true, rel=0.02)
    assert exponential_rul(t, np.full(t.size, 2.0), 99.0, 40.0, 500.0) == 500.0
