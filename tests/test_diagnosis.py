"""Fault detection, isolation and sensor validation (issue 11): the residuals' physics, causality,
isolation on a held-out fault fleet, plausibility checks and checked filter alarms."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pcm_phm.campaigns.plans import fault_plan
from pcm_phm.campaigns.runner import load_records
from pcm_phm.errors import InputError
from pcm_phm.pcm.diagnosis import (
    SIGNATURES,
    Diagnoser,
    ResidualModel,
    component_of,
    group_of,
    implausible_records,
    signatures,
)

# 1500 fh histories (the default) of 0.3 s snapshots: the 500 fh reference, then the fault
CFG = {"fault": {"healthy_max_fh": 1500.0, "onset_fh": 500.0, "duration_s": 0.3}}
FAULTS = [
    "actuator_leak:mra2:2e-12",
    "compensator_drift:1e+06",  # as the plan writes it
    "sensor_bias:dp_hp_filter:20000",
    "sensor_bias:dp_orifice:-20000",
]


def _records(faults: list[str], n: int, seed: int, clogging: bool = False) -> pd.DataFrame:
    plan = fault_plan(faults, n, seed=seed, config=CFG, clogging=clogging)
    return pd.concat([plan.run_task(t) for t in plan.tasks], ignore_index=True)


@pytest.fixture(scope="module")
def fs(quick_study: Path) -> pd.DataFrame:
    return load_records(quick_study / "fs-db")


@pytest.fixture(scope="module")
def fleets() -> dict[str, pd.DataFrame]:
    """Training (seed 11, 3 histories a fault) and held-out (seed 12, 2) fleets: the faults and fault-free histories,
    and fault-free clogging histories (the filter class)."""
    return {
        "train": _records(FAULTS, 3, 11),
        "train_filter": _records([], 3, 11, clogging=True),
        "test": _records(FAULTS, 2, 12),
        "test_filter": _records([], 3, 12, clogging=True),
    }


def test_residuals_are_zero_mean_on_new_filters_and_read_the_leak_flow(
    fs: pd.DataFrame, fleets: dict[str, pd.DataFrame]
) -> None:
    """Least squares with an intercept per condition: zero-mean residuals on the fit's own
    records; a servovalve leak raises the flow-balance residual by the extra filter flow that
    the simulation's truth column shows (within 15 %)."""
    model = ResidualModel.fit(fs)
    res = model.residuals(fs[fs["occlusion"] == 0])
    for col in ("r_filter", "r_flow", "r_supply"):  # normal equations: zero mean per condition
        spread = float(res[col].std())
        for _, g in res.groupby(fs.loc[res.index, "condition"]):
            assert abs(float(g[col].mean())) < 1e-8 * spread
    recs = fleets["test"]
    leak, ref = (recs[recs["fault"] == f] for f in ("actuator_leak:mra2:2e-12", "none"))
    after = leak["time_fh"].to_numpy() >= 500.0
    extra_true = leak["true_q_hp_filter_m3s"].to_numpy() - ref["true_q_hp_filter_m3s"].to_numpy()
    extra_res = (model.residuals(leak)["r_flow"].to_numpy()
                 - model.residuals(ref)["r_flow"].to_numpy())  # fmt: skip
    assert np.median(extra_true[after]) > 1e-5
    assert np.median(extra_res[after]) == pytest.approx(np.median(extra_true[after]), rel=0.15)
    np.testing.assert_allclose(extra_res[~after], 0.0, atol=1e-12)  # paired: same unit before


def test_signatures_are_causal(fs: pd.DataFrame, fleets: dict[str, pd.DataFrame]) -> None:
    """The signature at t is the same whatever the records after t hold."""
    model = ResidualModel.fit(fs)
    recs = fleets["test"][fleets["test"]["history_id"] == 1]
    full = signatures(recs, model)
    t = float(full["time_fh"].iloc[2])
    cut = recs[recs["time_fh"] <= t].copy()
    changed = recs.copy()
    later = changed["time_fh"] > t
    changed.loc[later, "dp_hp_filter_pa"] *= 3.0
    for other in (cut, changed):
        s = signatures(other, model)
        np.testing.assert_allclose(
            s[s["time_fh"] <= t][list(SIGNATURES)].to_numpy(),
            full[full["time_fh"] <= t][list(SIGNATURES)].to_numpy(),
        )


def test_isolation_on_a_held_out_fleet_and_no_false_abnormal(
    fs: pd.DataFrame, fleets: dict[str, pd.DataFrame]
) -> None:
    """Fitted on one fleet, scored on other units: every fault here is detected by its own
    signature after the onset and isolated to its component in at least 7 of the 8 faulty
    histories and the clogging filters; the fault-free healthy histories are not abnormal."""
    dg = Diagnoser.fit(fs, [(fleets["train"], False), (fleets["train_filter"], True)])
    # (the orifice sensor's -20 kPa bias reads below zero: plausibility, not the classifier)
    assert {"actuator", "pump", "sensor:dp_hp_filter", "filter"} <= set(dg.components)
    d = dg.diagnose(fleets["test"])
    fault = fleets["test"].groupby("history_id")["fault"].first()
    d["truth"] = [component_of(str(fault[h])) for h in d["history_id"]]
    none = d[d["truth"] == "healthy"]
    assert not np.isfinite(none["detection_time_fh"]).any()
    faulty = d[d["truth"] != "healthy"]
    assert (faulty["detection_time_fh"] >= 500.0).all()
    assert (faulty["component"] == faulty["truth"]).sum() >= 7
    f = dg.diagnose(fleets["test_filter"])
    assert (f["component"] == "filter").sum() >= 2


def test_the_trend_signature_tells_a_step_from_a_ramp(
    fs: pd.DataFrame, fleets: dict[str, pd.DataFrame]
) -> None:
    """``d_filter_trend`` is the slope of ``log dP_f`` in time: a ΔP reading scaled by a constant
    after the onset leaves it unchanged in every window past the step, exactly; one growing as
    ``exp(k t)`` adds ``k`` times the window's length; the jump fades once the step is a
    window old."""
    model = ResidualModel.fit(fs)
    recs = fleets["test"][fleets["test"]["fault"] == "none"]
    recs = recs[recs["history_id"] == recs["history_id"].iloc[0]]
    t = recs["time_fh"].to_numpy(float)
    base = signatures(recs, model)
    step, ramp = recs.copy(), recs.copy()
    step.loc[t >= 500.0, "dp_hp_filter_pa"] *= 1.3
    k_per_fh = 1.0e-3
    ramp["dp_hp_filter_pa"] *= np.exp(k_per_fh * np.maximum(t - 500.0, 0.0))
    s, r = signatures(step, model), signatures(ramp, model)
    past = base["time_fh"].to_numpy() >= 500.0 + 250.0 + 50.0  # the window starts after the step
    np.testing.assert_allclose(
        s.loc[past, "d_filter_trend"], base.loc[past, "d_filter_trend"], atol=1e-12
    )
    np.testing.assert_allclose(
        r.loc[past, "d_filter_trend"] - base.loc[past, "d_filter_trend"], k_per_fh * 250.0
    )
    later = base["time_fh"].to_numpy() >= 500.0 + 2 * 250.0 + 50.0
    np.testing.assert_allclose(
        s.loc[later, "d_filter_jump"], base.loc[later, "d_filter_jump"], atol=1e-12
    )
    np.testing.assert_allclose(s.loc[later, "d_filter"] - base.loc[later, "d_filter"], np.log(1.3))


def test_isolation_waits_for_its_snapshots_and_masks_from_then(
    fs: pd.DataFrame, fleets: dict[str, pd.DataFrame]
) -> None:
    """A signature isolation is made from the detection's snapshot and the next ones, and is
    dated at the last of them; a sensor fault's records are untrusted from that date on, not
    before (nothing is decided after the fact); leaks share one ambiguity group."""
    dg = Diagnoser.fit(fs, [(fleets["train"], False), (fleets["train_filter"], True)])
    test = fleets["test"]
    d = dg.diagnose(test).set_index("history_id")
    by_sig = d[d["by"] == "signature"]
    assert len(by_sig) >= 4
    z = dg.scaled_signatures(test)
    for hid, row in by_sig.iterrows():
        times = z.loc[z["history_id"] == hid, "time_fh"].to_numpy(float)
        after = times[times >= row["detection_time_fh"]]
        assert row["isolation_time_fh"] == after[min(dg.isolation_snapshots, len(after)) - 1]
        assert row["isolation_time_fh"] > row["detection_time_fh"]
    bad = dg.untrusted(test, "F_co", d.reset_index())
    hist, t = test["history_id"].to_numpy(), test["time_fh"].to_numpy(float)
    flagged = d[d["component"].isin(["sensor:dp_hp_filter", "sensor:dp_orifice"])]
    assert len(flagged) >= 2
    expect = np.zeros(len(test), dtype=bool)
    for hid, row in flagged.iterrows():
        expect |= (hist == hid) & (t >= row["isolation_time_fh"])
    np.testing.assert_array_equal(bad, expect)
    assert group_of("actuator") == group_of("relief_valve") != group_of("pump")
    assert (d["group"] == [group_of(c) for c in d["component"]]).all()


def test_plausibility_flags_stuck_missing_and_out_of_range_readings() -> None:
    t = np.repeat(np.arange(8) * 10.0, 2)
    rec = pd.DataFrame({
        "history_id": 0, "time_fh": t, "dp_hp_filter_pa": np.linspace(1e4, 2e4, 16),
        "dp_orifice_pa": np.linspace(5e4, 6e4, 16), "q_orifice_m3s": 8e-5,
        "q_actuators_lvdt_m3s": np.linspace(4e-5, 5e-5, 16), "p_supply_pa": np.linspace(2.07e7, 2.08e7, 16),
        "t_oil_c": np.linspace(40, 45, 16),
    })  # fmt: skip
    rec["q_orifice_m3s"] = np.linspace(8e-5, 9e-5, 16)
    assert not any(m.any() for m in implausible_records(rec).values())
    bad = rec.copy()
    bad.loc[10:, "dp_hp_filter_pa"] = 5.0e4  # stuck from record 10
    bad.loc[3, "t_oil_c"] = np.nan
    bad.loc[5, "p_supply_pa"] = 5.0e7  # above the 400 bar range
    m = implausible_records(bad)
    # causal: flagged from the 4th equal reading (record 13) on, when the run can be seen
    assert m["dp_hp_filter"][13:].all() and not m["dp_hp_filter"][:13].any()
    assert m["oil_temperature"][3] and m["oil_temperature"].sum() == 1
    assert m["supply_pressure"][5] and m["supply_pressure"].sum() == 1


def test_checked_alarms_withdraw_sensor_false_alarms_and_keep_clogging(
    fs: pd.DataFrame, fleets: dict[str, pd.DataFrame]
) -> None:
    """Through the Pipeline: a biased orifice ΔP sensor alarms F_co without validation and not
    with it; a clogging filter still alarms with it, no earlier than without (held until the
    diagnosis is available)."""
    from pcm_phm.features import FeatureModel
    from pcm_phm.features.model import with_features
    from pcm_phm.pipeline import Pipeline

    dg = Diagnoser.fit(fs, [(fleets["train"], False), (fleets["train_filter"], True)])
    fm = FeatureModel.fit(fs)
    fsf = with_features(fs, fm)
    recs = with_features(fleets["test"], fm)
    bias = recs[recs["fault"] == "sensor_bias:dp_orifice:-20000"]
    plain = Pipeline(fsf, "F_co").detect(bias).per_history
    checked = Pipeline(fsf, "F_co", validator=dg).detect(bias).per_history
    assert plain["alarmed"].all() and not checked["alarmed"].any()
    clog = with_features(fleets["test_filter"], fm)
    a = Pipeline(fsf, "F_co").detect(clog).per_history.set_index("history_id")
    b = Pipeline(fsf, "F_co", validator=dg).detect(clog).per_history.set_index("history_id")
    assert b["alarmed"].sum() >= 2
    ok = b["alarmed"]
    assert (b.loc[ok, "detection_time_fh"] >= a.loc[ok, "detection_time_fh"]).all()


def test_bad_inputs_are_clear_errors(fs: pd.DataFrame) -> None:
    with pytest.raises(InputError, match="fault"):
        component_of("actuator_leek:mra1:1e-12")
    assert component_of("none", clogging=True) == "filter"
    assert component_of("sensor_gain:lvdt_tra:-0.1") == "sensor:lvdt"
    assert component_of("compensator_drift:1e5") == "pump"
    model = ResidualModel.fit(fs)
    rec = fs.head(3).copy()
    rec["condition"] = "aerobatics"
    with pytest.raises(InputError, match="condition"):
        model.residuals(rec)
    with pytest.raises(InputError, match="records"):
        model.residuals(fs.drop(columns=["p_supply_pa"]).head(3))


def test_fault_study_tables_from_a_diagnosis(
    fs: pd.DataFrame, fleets: dict[str, pd.DataFrame], tmp_path: Path
) -> None:
    """The fault study's diagnosis outputs: per-fault signature detection with its interval,
    the confusion matrix on the detected faulty histories (its counts add up to ``n``), the
    fault-free histories' false abnormal count, the figure and the JSON layout."""
    from pcm_phm.studies.fault_study import (
        diagnosis_frame,
        isolation_summary,
        plot_confusion,
        signature_table,
        table_to_json,
        training_faults,
    )

    dg = Diagnoser.fit(fs, [(fleets["train"], False), (fleets["train_filter"], True)])
    diag = pd.concat(
        [diagnosis_frame(dg, fleets["test"], False, 500.0),
         diagnosis_frame(dg, fleets["test_filter"], True, 500.0)], ignore_index=True,
    )  # fmt: skip
    assert set(diag["fault"]) == {*FAULTS, "none", "clogging"}
    sig = signature_table(diag)
    for r in sig.to_dict(orient="records"):
        assert r["detection_rate_lo"] <= r["detection_rate"] <= r["detection_rate_hi"]
        assert 0 <= r["n_isolated_correctly"] <= r["n_detected"] <= r["n_histories"]
    assert sig.set_index("fault").loc["clogging", "component"] == "filter"
    iso = isolation_summary(diag, dg.components)
    assert sum(sum(r.values()) for r in iso["confusion"].values()) == iso["n"]
    assert iso["n_correct"] == sum(r.get(t, 0) for t, r in iso["confusion"].items())
    lo, hi = iso["accuracy_ci"]
    assert lo <= iso["accuracy"] <= hi and iso["false_abnormal"]["n"] == 2
    assert plot_confusion(iso, tmp_path / "c.png").stat().st_size > 1000
    table = pd.DataFrame([{
        "feature": "F_co", "fault": "none", "n_histories": 2, "n_alarms": 0,
        "false_alarm_rate": 0.0, "false_alarm_rate_lo": 0.0, "false_alarm_rate_hi": 0.84,
        "false_alarm_rate_upper95": 0.78, "n_alarms_before_onset": 0,
    }])  # fmt: skip
    out = table_to_json(table, {"onset_fh": 500.0}, None, sig, iso)
    assert set(out["signature_detection"]) == set(sig["fault"]) and out["isolation"] is iso
    # training: every default kind at other severities, plus a place the defaults lack (MRA2)
    train = training_faults(FAULTS)
    assert set(FAULTS) & set(train) == {"actuator_leak:mra2:2e-12"}
    assert {f.partition(":")[0] for f in train} >= {f.partition(":")[0] for f in FAULTS}
