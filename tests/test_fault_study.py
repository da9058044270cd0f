"""The fault database (healthy filters with one fault from an onset on) and the filter false
alarms under faults (issue 11): records, determinism, the false-alarm table and the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pcm_phm.campaigns.plans import fault_plan
from pcm_phm.errors import InputError
from pcm_phm.studies.fault_study import default_faults

SMALL = {"fault": {"healthy_max_fh": 40.0, "onset_fh": 20.0, "duration_s": 0.3}}


def test_fault_histories_share_units_and_differ_only_after_onset() -> None:
    """Task 1 of two fault plans with the same seed is the same unit, the same snapshots: its
    records agree before the onset and differ after it by the fault's physics (an actuator's
    internal leakage is extra filter flow; a check-valve seat leak does nothing in flight)."""
    leak = fault_plan(["actuator_leak:mra1:2e-12"], 1, seed=3, config=SMALL)
    check = fault_plan(["check_leak:1e-7"], 1, seed=3, config=SMALL)
    a, b = leak.run_task(leak.tasks[1]), check.run_task(check.tasks[1])
    assert list(a["fault"].unique()) == ["actuator_leak:mra1:2e-12"]
    assert (a["fault_active"] == (a["time_fh"] >= 20.0)).all()
    before, after = a["time_fh"] < 20.0, a["time_fh"] >= 20.0
    np.testing.assert_array_equal(
        a.loc[before, "dp_hp_filter_pa"], b.loc[before, "dp_hp_filter_pa"]
    )
    assert (a["occlusion"] == 0).all() and a["healthy"].all()
    extra = (
        a.loc[after, "true_q_hp_filter_m3s"].to_numpy()
        - b.loc[after, "true_q_hp_filter_m3s"].to_numpy()
    )
    assert np.all(extra > 0)  # about g·Δp: 2e-12 m^3/(s Pa) x ~2e7 Pa ≈ 4e-5 m^3/s at 40 °C
    assert 5e-6 < np.median(extra) < 1e-4
    ref = leak.run_task(leak.tasks[0])
    assert (ref["fault"] == "none").all() and not ref["fault_active"].any()
    # paired design: the fault-free history is the same unit, the same snapshots
    np.testing.assert_array_equal(
        ref.loc[before, "dp_hp_filter_pa"], a.loc[before, "dp_hp_filter_pa"]
    )
    np.testing.assert_allclose(  # a check-valve seat leak is negligible in flight (valve open)
        b["true_q_hp_filter_m3s"][after], ref["true_q_hp_filter_m3s"][after], rtol=1e-5
    )
    again = leak.run_task(leak.tasks[1])
    np.testing.assert_array_equal(again["dp_hp_filter_pa"], a["dp_hp_filter_pa"])


def test_bad_fault_plans_are_clear_errors() -> None:
    with pytest.raises(InputError, match="faults"):
        fault_plan([], 1)
    with pytest.raises(InputError, match="faults"):
        fault_plan(["actuator_leek:mra1:1e-12"], 1)
    with pytest.raises(InputError, match="onset_fh"):
        fault_plan(["air:0.01"], 1, config={"fault": {"healthy_max_fh": 40.0, "onset_fh": 50.0}})
    # 8 kinds x 2 severities, 8 sensor faults x 2, 3 growing faults
    assert len(default_faults()) == 35 and all(f.count(":") >= 1 for f in default_faults())
    assert sum("@1000fh" in f for f in default_faults()) == 3
    many = fault_plan(default_faults(), 1, config=SMALL)  # the same kind at several severities
    assert len(many.tasks) == 36 and many.config["faults"] == [
        str(f) for f in many.config["faults"]
    ]


def test_fault_study_cli_on_the_quick_study(quick_study: Path, tmp_path: Path) -> None:
    """Two faults, two histories each, on the quick study's FS database: faults.json with every
    fault and feature, a figure, exit 0; a bad fault exits 2 with one line."""
    out = tmp_path / "faults"
    cmd = [sys.executable, "-m", "pcm_phm.cli", "faults", "--fs-db", str(quick_study / "fs-db"),
           "--out", str(out), "--fault", "actuator_leak:tra:2e-12", "--fault", "air:0.05",
           "--histories", "2", "--filter-histories", "0"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    res = json.loads((out / "faults.json").read_text())
    assert set(res["faults"]) == {"none", "actuator_leak:tra:2e-12", "air:0.05"}
    for per in res["faults"].values():
        for feat in ("F_co", "F_AS"):
            v = per[feat]
            assert v["n_histories"] == 2 and 0 <= v["n_alarms"] <= 2
            lo, hi = v["false_alarm_rate_ci"]
            assert lo <= v["false_alarm_rate"] <= hi and v["false_alarm_rate_upper95"] <= hi
    for feat in ("F_co", "F_AS"):  # pooled over the faults (not the fault-free reference)
        pooled = res["pooled"][feat]
        assert pooled["n_histories"] == 4
        assert pooled["n_alarms"] == sum(
            res["faults"][f][feat]["n_alarms"] for f in res["faults"] if f != "none"
        )
        assert "n_alarms_validated" not in pooled and "isolation" not in res  # no diagnosis
    # the LP filter's pop-up indicator, per fault: the histories it showed in after the onset
    lp = res["lp_filter_indicator"]
    assert set(lp) == set(res["faults"])
    for v in lp.values():
        assert v["n_histories"] == 2 and 0 <= v["n_on"] <= 2 and 0 <= v["n_on_before_onset"] <= 2
    assert lp["none"]["n_on"] == 0  # a healthy LP filter never reaches its 70 psid
    assert (out / "false_alarms.png").stat().st_size > 1000
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert (
        again.returncode == 2 and "overwrite" in again.stderr
    )  # outputs are not replaced silently
    bad = subprocess.run([*cmd[:6], "--out", str(tmp_path / "x"), "--fault", "air:9"],
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def test_clogging_fault_histories_and_ra_under_faults(quick_study: Path, tmp_path: Path) -> None:
    """Run-to-failure histories with a fault (the testing database's end of life and wear): the
    RUL accuracy under the fault and its change against the fault-free histories of the same
    database, from the API."""
    import pcm_phm
    from pcm_phm.campaigns.plans import fault_plan

    plan = fault_plan(["actuator_leak:tra:2e-12"], 1, seed=2, config=SMALL, clogging=True)
    df = plan.run_task(plan.tasks[1])
    assert not df["healthy"].any() and np.isfinite(df["eol_fh"].iloc[0])
    assert df["fault_active"].any() and not df.loc[df["time_fh"] < 20.0, "fault_active"].any()
    assert len(plan.extra_manifest["critical_degradation"]) == 2
    res = pcm_phm.run_fault_study(
        quick_study / "fs-db", tmp_path / "faults-clog", ["actuator_leak:tra:2e-12"],
        histories=1, clogging=True, particles=100, filter_histories=0,
    )  # fmt: skip
    ra = res["ra_under_faults"]
    assert set(ra) == {"none", "actuator_leak:tra:2e-12"}
    for feat in ("F_co", "F_AS"):
        assert ra["none"][feat]["ra_change"] == 0.0
        v = ra["actuator_leak:tra:2e-12"][feat]
        if v["ra_mean"] is not None:
            assert v["ra_change"] == pytest.approx(v["ra_mean"] - ra["none"][feat]["ra_mean"])


def test_a_growing_fault_rises_from_its_onset_and_a_step_is_unchanged() -> None:
    """A ramp (``@RAMPfh``) scales the fault by the flight hours since the onset: a filter ΔP
    sensor's zero that drifts over its service reads as the paired step bias times the share of
    the ramp, 0 at the onset; the step's records are those of the same plan without a ramp."""
    from pcm_phm.physics.faults import Fault, parse_fault

    cfg = {"fault": {"healthy_max_fh": 60.0, "onset_fh": 10.0, "duration_s": 0.3, "step_fh": 10.0}}
    step = fault_plan(["sensor_bias:dp_hp_filter:20000"], 1, seed=4, config=cfg)
    ramp = fault_plan(["sensor_bias:dp_hp_filter:20000@40fh"], 1, seed=4, config=cfg)
    none = step.run_task(step.tasks[0])
    a, b = step.run_task(step.tasks[1]), ramp.run_task(ramp.tasks[1])
    assert list(b["fault"].unique()) == ["sensor_bias:dp_hp_filter:20000@40fh"]
    bias_step = (a["dp_hp_filter_pa"] - none["dp_hp_filter_pa"]).to_numpy()
    bias_ramp = (b["dp_hp_filter_pa"] - none["dp_hp_filter_pa"]).to_numpy()
    share = np.clip((b["time_fh"].to_numpy() - 10.0) / 40.0, 0.0, 1.0) * b["fault_active"]
    # the reading is quantised (10 Pa) after the bias: within a step of the scaled bias
    np.testing.assert_allclose(bias_ramp, share * 20000.0, atol=10.0)
    np.testing.assert_allclose(bias_step[a["fault_active"].to_numpy()], 20000.0, atol=10.0)
    assert (
        b.loc[b["time_fh"] == 30.0, "fault_applied"].iloc[0]
        == "sensor_bias:dp_hp_filter:10000@40fh"
    )
    assert parse_fault("actuator_leak:mra1:1e-12@500fh").at(250.0) == Fault(
        "actuator_leak", 5e-13, "mra1", 500.0
    )
    assert parse_fault("air:0.01").at(1e6) == parse_fault("air:0.01")  # a step: itself
    for bad, field_value in (
        ("air:0.01@0fh", "0fh"),
        ("air:0.01@100", "100"),
        ("air:0.01@xfh", "xfh"),
    ):
        with pytest.raises(InputError, match="ramp") as err:
            parse_fault(bad)
        assert err.value.value == field_value
    with pytest.raises(InputError, match="no ramp for sensor_stuck"):
        fault_plan(["sensor_stuck:dp_hp_filter:1e5@100fh"], 1, config=cfg)
