"""``pcm-phm maintenance`` end to end on the quick study, the study's maintenance stage and its
report section, and bad input: one line, exit 2, nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import pcm_phm
from pcm_phm.cli import main

KEYS = (
    "name", "parameter", "cost_per_fh", "cost_per_fh_ci", "life_used_fraction",
    "in_flight_events_per_1e5_fh", "unscheduled_removals_per_1e5_fh", "availability",
)  # fmt: skip
FAST = ["--helicopters", "10", "--years", "8"]  # 4800 fh each: a few 3000 fh lives


def test_cli_writes_the_table_and_the_figure(
    quick_study: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "maint"
    assert main(["maintenance", "--study", str(quick_study), "--out", str(out), *FAST]) == 0
    data = json.loads((out / "maintenance.json").read_text())
    names = {p["name"] for p in data["policies"]}
    assert names == {
        "scheduled", "weibull_optimal", "indicator", "condition_based", "oracle",
        "oracle_inspection",
    }  # fmt: skip
    for p in data["policies"]:
        for key in KEYS:
            assert key in p, key
        lo, hi = p["cost_per_fh_ci"]
        assert lo <= hi and p["cost_per_fh"] > 0
        assert 0.0 <= p["availability"] <= 1.0
    assert data["fleet"] == "evaluation" and data["selection"]["fleet"] == "development"
    assert data["selection"]["scheduled_interval_fh"] in {
        p["parameter"] for p in data["policies"] if p["name"] == "scheduled"
    }
    assert any(p["manual"] for p in data["policies"])
    assert sum(p["selected"] for p in data["policies"]) == 2
    oracle = next(p for p in data["policies"] if p["name"] == "oracle")
    assert oracle["in_flight_events_per_1e5_fh"] == 0.0
    assert (out / "maintenance_risk_cost.png").stat().st_size > 5000
    assert "chosen on development" in capsys.readouterr().out
    # an existing output is refused without --overwrite, then replaced with it
    assert main(["maintenance", "--study", str(quick_study), "--out", str(out), *FAST]) == 2
    assert "maintenance.json" in capsys.readouterr().err
    args = ["maintenance", "--study", str(quick_study), "--out", str(out), *FAST, "--overwrite"]
    assert main(args) == 0
    again = json.loads((out / "maintenance.json").read_text())
    again.pop("timings_s"), data.pop("timings_s")
    assert again == data  # same seed, same result


def test_api_result_object(quick_study: Path, tmp_path: Path) -> None:
    res = pcm_phm.run_maintenance(
        quick_study, helicopters=5, years=2.0, policies="scheduled,condition_based", seed=1
    )
    df = res.to_pandas()
    assert set(df["name"]) == {"scheduled", "condition_based"}
    assert res.selection["p"] in set(df["parameter"])
    assert res.plot(tmp_path / "f.png").stat().st_size > 5000
    assert not (tmp_path / "maintenance.json").exists()  # no out_dir: nothing written


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--policies", "scheduled,oracel"], "--policies='oracel' is not valid"),
        (["--intervals", "300,-100"], "--intervals=-100.0 is not valid"),
        (["--inspection-interval", "-5"], "--inspection-interval=-5.0 is not valid"),
        (["--years", "0"], "--years=0.0 is not valid"),
        (["--utilisation", "30000"], "--utilisation=30000.0 is not valid"),  # > 24 h a day
        (["--margin", "1000"], "--margin=1000.0 is not valid"),
        (["--p-values", "0.1,2"], "--p-values=2.0 is not valid"),
        (["--feature", "F_xx"], "--study="),
    ],
)
def test_bad_input_one_line_exit_2_nothing_written(
    quick_study: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    extra: list[str],
    message: str,
) -> None:
    out = tmp_path / "m"
    assert main(["maintenance", "--study", str(quick_study), "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pcm-phm maintenance: error: ") and message in err
    assert len(err.splitlines()) == 1
    assert not out.exists()


def test_missing_study_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m"
    assert main(["maintenance", "--study", str(tmp_path / "nope"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "--study=" in err and "an existing study folder" in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_study_stage_and_report_section(quick_study: Path) -> None:
    m = json.loads((quick_study / "metrics.json").read_text())
    assert m["timings_s"]["maintenance"] >= 0.0
    stages = list(m["timings_s"])
    assert stages.index("maintenance") == len(stages) - 2  # last before the report
    assert m["maintenance"]["selection"]["fleet"] == "development"
    data = json.loads((quick_study / "maintenance.json").read_text())
    assert data["fleet_spec"]["helicopters"] == m["config"]["maintenance"]["helicopters"]
    assert (quick_study / "figures" / "maintenance_risk_cost.png").is_file()
    html = (quick_study / "report.html").read_text()
    assert 'id="maintenance"' in html and "maintenance_risk_cost.png" in html
    assert "chosen on development" in html


def test_assess_gives_the_replacement_deadline(tmp_path: Path) -> None:
    """``replace_before`` = time + the RUL's 5th percentile: P(EoL before it) = 5 %."""
    import numpy as np
    import pandas as pd

    from pcm_phm.api.records import REPLACE_RISK

    rng = np.random.default_rng(1)
    t = np.arange(0.0, 250.05, 0.1)
    dp = 0.5e5 * np.exp(np.log(10.0) / 250.0 * t) * (1 + 0.02 * rng.standard_normal(t.size))
    pd.DataFrame({"time_s": t, "dp_kpa": dp / 1e3}).to_csv(tmp_path / "a.csv", index=False)
    with pytest.warns(UserWarning, match="prior is weak"):
        res = pcm_phm.assess(
            [tmp_path / "a.csv"], 500.0, time_col="time_s", dp_unit="kPa", dp_col="dp_kpa",
            particles=200,
        )  # fmt: skip
    df = res.to_pandas()
    rule = df["replace_before_s"].to_numpy(dtype=float)
    expected = (df["time_s"] + df["rul_p05_s"]).to_numpy(dtype=float)
    assert np.array_equal(np.isnan(rule), np.isnan(df["rul_p05_s"].to_numpy(dtype=float)))
    assert np.allclose(rule[~np.isnan(rule)], expected[~np.isnan(rule)])
    assert (~np.isnan(rule)).any() and np.isnan(rule[0])  # before detection: no rule
    assert REPLACE_RISK == 0.05
