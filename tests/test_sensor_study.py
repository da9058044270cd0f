"""Sensor specifications (params.toml) and the filter ΔP sensor-class emulation of the sensor study."""

from __future__ import annotations

import copy
import tomllib
from importlib import resources

import numpy as np
import pandas as pd
import pytest

from pcm_phm.errors import InputError
from pcm_phm.physics.params import OFFSET_FROM_ACCURACY, default_params, params_from_dict
from pcm_phm.studies.sensor_study import with_dp_accuracy


def _table() -> dict:
    text = resources.files("pcm_phm.physics").joinpath("params.toml").read_text()
    return tomllib.loads(text)


def test_every_default_sensor_spec_is_consistent() -> None:
    s = default_params().sensors
    for name in ("supply_pressure", "dp_hp_filter", "dp_orifice", "oil_temperature", "lvdt",
                 "reservoir_level"):  # fmt: skip
        spec = getattr(s, name)
        assert spec.offset_std == pytest.approx(OFFSET_FROM_ACCURACY * spec.accuracy_fs * spec.span)
        assert spec.resolution <= spec.noise_std <= spec.accuracy_fs * spec.span
        assert spec.bandwidth_hz >= 0.5 * spec.rate_hz
    dp = s.dp_hp_filter
    assert (dp.range_lo, dp.range_hi, dp.accuracy_fs) == (0.0, 1.0e6, 0.001)  # 10 bar, 0.1 % FS
    worse = dp.with_accuracy(0.01)
    assert worse.offset_std == pytest.approx(10 * dp.offset_std) and worse.noise_std == dp.noise_std
    with pytest.raises(InputError, match="accuracy_fs"):
        dp.with_accuracy(0.0)


@pytest.mark.parametrize(
    ("key", "value", "field"),
    [
        ("offset_std", 300.0, "offset_std"),  # disagrees with 0.5 x 0.1 % x 10 bar = 500 Pa
        ("resolution", 400.0, "resolution"),  # coarser than the noise
        ("bandwidth_hz", 100.0, "bandwidth_hz"),  # below half the 1 kHz sample rate
        ("accuracy_fs", 1.5, "accuracy_fs"),
        ("range", [1.0e6, 0.0], "range"),
    ],
)
def test_an_inconsistent_sensor_spec_is_a_clear_error(key: str, value: object, field: str) -> None:
    data = copy.deepcopy(_table())
    data["sensors"]["dp_hp_filter"]["value"][key] = value
    with pytest.raises(InputError, match=f"sensors.dp_hp_filter.{field}"):
        params_from_dict(data)
    data = copy.deepcopy(_table())
    del data["sensors"]["dp_orifice"]["value"]["noise_std"]
    with pytest.raises(InputError, match="sensors.dp_orifice"):
        params_from_dict(data)


def _records(rng: np.random.Generator) -> pd.DataFrame:
    """Three units, each with its own offset and per-record noise, as the databases hold them."""
    unit = np.repeat([0, 1, 2], 400)
    true = rng.uniform(5e4, 3e5, unit.size)
    offset = np.array([400.0, -700.0, 150.0])[unit]
    noise = 300.0 / np.sqrt(250) * rng.standard_normal(unit.size)
    return pd.DataFrame(
        {"history_id": unit, "true_dp_hp_filter_pa": true, "dp_hp_filter_pa": true + offset + noise,
         "t_oil_c": rng.uniform(30, 60, unit.size)}
    )  # fmt: skip


def test_emulated_sensor_class_scales_each_units_offset_only() -> None:
    df = _records(np.random.default_rng(0))
    same = with_dp_accuracy(df, 0.001, 0.001, "history_id")
    np.testing.assert_allclose(same["dp_hp_filter_pa"], df["dp_hp_filter_pa"], rtol=0, atol=1e-9)
    worse = with_dp_accuracy(df, 0.005, 0.001, "history_id")
    err0 = df["dp_hp_filter_pa"] - df["true_dp_hp_filter_pa"]
    err1 = worse["dp_hp_filter_pa"] - worse["true_dp_hp_filter_pa"]
    off0, off1 = err0.groupby(df["history_id"]).mean(), err1.groupby(df["history_id"]).mean()
    np.testing.assert_allclose(off1, 5.0 * off0, rtol=1e-12)  # the offsets follow the class
    np.testing.assert_allclose(
        err1 - err1.groupby(df["history_id"]).transform("mean"),
        err0 - err0.groupby(df["history_id"]).transform("mean"),
        atol=1e-9,
    )  # fmt: skip  (the same noise draw)
    pd.testing.assert_frame_equal(worse.drop(columns="dp_hp_filter_pa"),
                                  df.drop(columns="dp_hp_filter_pa"))  # fmt: skip
    with pytest.raises(InputError, match="true_dp_hp_filter_pa"):
        with_dp_accuracy(df.drop(columns="true_dp_hp_filter_pa"), 0.005, 0.001, "history_id")


# --- classes of transducer that can be bought (physics/sensor_classes.toml) ---------------------


def test_the_packaged_classes_load_with_a_source_for_every_term() -> None:
    from pcm_phm.physics.sensor_classes import get_sensor_class, load_sensor_classes

    classes = load_sensor_classes()["dp_hp_filter"]
    assert {"laboratory", "hydraulic_0p25", "hydraulic_0p5", "process_dp"} <= set(classes)
    for c in classes.values():
        assert set(c.sources) == set(c.terms) and all(c.sources.values())
        assert "accuracy_fs" in c.terms
    base = default_params().sensors.dp_hp_filter
    assert classes["laboratory"].apply(base) == base  # the databases' own sensor
    std = get_sensor_class("dp_hp_filter", "hydraulic_0p5").apply(base)
    # 0.5 % + 0.5 % span + 65 K x (0.025 + 0.025) %/K
    assert std.total_error_band_fs() == pytest.approx(0.005 + 0.005 + 65 * 5e-4)
    assert std.offset_std == pytest.approx(OFFSET_FROM_ACCURACY * 0.005 * base.span)
    with pytest.raises(InputError) as err:
        get_sensor_class("dp_hp_filter", "laboratry")
    assert err.value.field == "sensor_class" and "laboratory" in err.value.allowed


def test_a_bad_class_file_names_the_entry(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from pcm_phm.physics.sensor_classes import load_sensor_classes

    bad = tmp_path / "c.toml"
    bad.write_text('[dp_hp_filter.x]\naccuracy_fs = { value = 0.002, source = "s" }\n'
                   'thermal_zero_fs_per_c = { value = -1e-4, source = "s" }\n')  # fmt: skip
    with pytest.raises(InputError) as err:
        load_sensor_classes(bad)
    assert err.value.field == "sensor_classes.dp_hp_filter.x.thermal_zero_fs_per_c"
    bad.write_text('[dp_hp_filter.x]\nthermal_zero = { value = 1e-4, source = "s" }\n')
    with pytest.raises(InputError, match="thermal_zero_fs_per_c"):
        load_sensor_classes(bad)


def _fleet(n_units: int = 400) -> pd.DataFrame:
    """Records of ``n_units`` histories, 3 snapshots each at 0, 1000 and 4000 fh, 0.3 bar ΔP."""
    hid = np.repeat(np.arange(n_units), 3)
    return pd.DataFrame({
        "history_id": hid, "time_fh": np.tile([0.0, 1000.0, 4000.0], n_units),
        "t_oil_c": np.tile([25.0, 85.0, 25.0], n_units),
        "dp_hp_filter_pa": 3.0e4, "true_dp_hp_filter_pa": 3.0e4,
    })  # fmt: skip


def test_datasheet_terms_on_records_follow_each_units_draws() -> None:
    from dataclasses import replace

    from pcm_phm.studies.sensor_study import with_datasheet_terms

    base = default_params().sensors.dp_hp_filter
    rec = _fleet()
    assert with_datasheet_terms(rec, base, "history_id", 0) is rec  # no terms: the records
    thermal = replace(base, thermal_zero_fs_per_c=2e-4)
    out = with_datasheet_terms(rec, thermal, "history_id", 0, hours_column="time_fh")
    err = (out["dp_hp_filter_pa"] - rec["dp_hp_filter_pa"]).to_numpy().reshape(-1, 3)
    assert np.allclose(err[:, 0], 0.0) and np.allclose(err[:, 2], 0.0)  # at 25 degC: none
    # at 85 degC each unit's own coefficient x FS x 60 K, coefficients ~ N(0, 1e-4)
    assert (err[:, 1] / (base.span * 60.0)).std() == pytest.approx(1e-4, rel=0.1)
    again = with_datasheet_terms(rec, thermal, "history_id", 0, hours_column="time_fh")
    assert out.equals(again)  # seeded by (seed, unit)
    other = with_datasheet_terms(rec, thermal, "history_id", 1, hours_column="time_fh")
    assert not out.equals(other)
    drift = replace(base, drift_fs_per_1000h=2e-3)
    d = with_datasheet_terms(rec, drift, "history_id", 0, hours_column="time_fh")
    e = (d["dp_hp_filter_pa"] - rec["dp_hp_filter_pa"]).to_numpy().reshape(-1, 3)
    # a random walk from 0 at installation: ±2σ = 0.2 % FS after 1000 h, twice that after 4000 h
    assert np.allclose(e[:, 0], 0.0)
    assert e[:, 1].std() == pytest.approx(1e-3 * base.span, rel=0.12)
    assert e[:, 2].std() == pytest.approx(2e-3 * base.span, rel=0.12)


def test_a_range_scales_the_full_scale_terms_and_saturates() -> None:
    from pcm_phm.studies.sensor_study import range_spec, with_dp_sensor

    base = default_params().sensors.dp_hp_filter
    six = range_spec(base, 6.0e5)
    assert six.offset_std == pytest.approx(0.6 * base.offset_std)
    assert six.noise_std == pytest.approx(0.6 * base.noise_std) and six.range_hi == 6.0e5
    rng = np.random.default_rng(3)
    n_units, per = 200, 5
    true = np.tile([1.0e5, 2.0e5, 3.0e5, 5.0e5, 7.0e5], n_units)
    offsets = np.repeat(rng.normal(0.0, base.offset_std, n_units), per)
    noise = rng.normal(0.0, 30.0, n_units * per)
    rec = pd.DataFrame({"history_id": np.repeat(np.arange(n_units), per),
                        "dp_hp_filter_pa": true + offsets + noise, "true_dp_hp_filter_pa": true})  # fmt: skip
    same = with_dp_sensor(rec, base, base, "history_id")
    assert np.allclose(same["dp_hp_filter_pa"], rec["dp_hp_filter_pa"])
    out = with_dp_sensor(rec, six, base, "history_id")["dp_hp_filter_pa"].to_numpy()
    err = (out - true).reshape(n_units, per)
    assert np.all(out <= 6.0e5) and np.allclose(out.reshape(n_units, per)[:, 4], 6.0e5)
    # below the range the offset and the noise both scale with the span: the error x 0.6
    base_err = (offsets + noise).reshape(n_units, per)
    assert np.allclose(err[:, :4], 0.6 * base_err[:, :4])
    with pytest.raises(InputError, match="ranges_pa"):
        range_spec(base, -1.0)


def test_the_recommendation_is_the_cheapest_sensor_that_meets_the_goals() -> None:
    from pcm_phm.studies.sensor_study import cheapest_meeting_goals

    def row(sensor: str, teb: float, det: float, ra: float, rng_pa: float = 1e6) -> dict:  # type: ignore[type-arg]
        return {"feature": "F_co", "sensor": sensor, "teb_fs": teb / 100, "teb_pct_fs": teb,
                "range_pa": rng_pa, "detection_degradation_median": det, "ra_lambda": ra}  # fmt: skip

    rows = [row("lab", 0.1, 0.21, 0.90), row("a", 2.0, 0.35, 0.85), row("b", 4.0, 0.45, 0.70),
            row("a", 2.0, 0.30, 0.86, 6e5)]  # fmt: skip
    rec = cheapest_meeting_goals(rows, "F_co")
    assert rec["meets_goals"] and rec["sensor"] == "a" and rec["range_pa"] == 1e6
    # at the same sensor, the procedure without a trim; a trim that makes a cheaper one enough
    trim = {"zero_trim": True, "procedure": "ground_run+zero_trim"}
    plain = {"zero_trim": False, "procedure": "all"}
    both = [{**row("a", 2.0, 0.30, 0.86), **trim}, {**row("a", 2.0, 0.31, 0.85), **plain}]
    assert cheapest_meeting_goals(both, "F_co")["procedure"] == "all"
    cheaper = [*both, {**row("b", 4.0, 0.30, 0.84), **trim}, {**row("b", 4.0, 0.45, 0.2), **plain}]
    best = cheapest_meeting_goals(cheaper, "F_co")
    assert (best["sensor"], best["procedure"]) == ("b", "ground_run+zero_trim")
    none = cheapest_meeting_goals([row("b", 4.0, 0.45, 0.70)], "F_co")
    assert not none["meets_goals"] and none["missed_by"] == pytest.approx(
        {"detection_degradation_median": 0.05, "ra_lambda": 0.10}
    )


def test_a_zero_trim_cancels_the_zero_at_the_trim_and_leaves_the_rest() -> None:
    from dataclasses import replace

    from pcm_phm.studies.sensor_study import TRIM_DURATION_S, with_datasheet_terms, with_dp_sensor

    base = default_params().sensors.dp_hp_filter
    rec = _fleet(400)
    thermal = replace(base, thermal_zero_fs_per_c=2e-4)
    raw = with_datasheet_terms(rec, thermal, "history_id", 0, hours_column="time_fh")
    e_raw = (raw["dp_hp_filter_pa"] - rec["dp_hp_filter_pa"]).to_numpy().reshape(-1, 3)
    # trimmed at 25 degC, read at 25 / 85 / 25: the thermal zero between trim and record stays,
    # the same unit's coefficient (its draws as without the trim), plus a bow and the trim's noise
    at25 = rec.assign(ambient_c=25.0)
    t25 = with_datasheet_terms(at25, thermal, "history_id", 0, "time_fh", trim_column="ambient_c")
    own = with_datasheet_terms(rec, thermal, "history_id", 0, "time_fh", trim_column="t_oil_c")
    e25 = (t25["dp_hp_filter_pa"] - rec["dp_hp_filter_pa"]).to_numpy().reshape(-1, 3)
    e_own = (own["dp_hp_filter_pa"] - rec["dp_hp_filter_pa"]).to_numpy().reshape(-1, 3)
    assert np.allclose(e25 - e_own, e_raw, atol=1e-6)
    # trimmed at its own temperature a unit's error is its bow at 30 kPa plus one trim noise a
    # flight: the bow ±accuracy_fs (±2σ) x FS x 4u(1 - u), the same at every record
    u = 3.0e4 / base.span
    bow_std = 0.5 * base.accuracy_fs * base.span * 4.0 * u * (1.0 - u)
    trim_std = base.noise_std / np.sqrt(base.rate_hz * TRIM_DURATION_S)
    assert e_own.mean(axis=1).std() == pytest.approx(
        np.hypot(bow_std, trim_std / np.sqrt(3)), rel=0.12
    )
    assert (e_own - e_own.mean(axis=1, keepdims=True)).std() == pytest.approx(
        trim_std * np.sqrt(2.0 / 3.0), rel=0.12
    )
    # a drift accumulated over the flight hours cancels at each flight's trim
    drift = replace(base, drift_fs_per_1000h=2e-3)
    d_own = with_datasheet_terms(rec, drift, "history_id", 0, "time_fh", trim_column="t_oil_c")
    assert np.allclose(d_own["dp_hp_filter_pa"], own["dp_hp_filter_pa"])
    # the trim removes the unit's offset (with_dp_sensor), the window's noise stays
    rng = np.random.default_rng(5)
    off = np.repeat(rng.normal(0.0, base.offset_std, 400), 3)
    noisy = rec.assign(
        dp_hp_filter_pa=rec["dp_hp_filter_pa"] + off + rng.normal(0.0, 10.0, off.size)
    )
    trimmed = with_dp_sensor(noisy, base, base, "history_id", zero_trim=True)
    err = (trimmed["dp_hp_filter_pa"] - rec["true_dp_hp_filter_pa"]).to_numpy()
    assert np.abs(err).max() < 60.0 and np.abs(noisy["dp_hp_filter_pa"] - 3.0e4).max() > 1000.0
    with pytest.raises(InputError, match="ambient_c"):
        with_datasheet_terms(rec, thermal, "history_id", 0, trim_column="ambient_c")


def test_procedures_parse_and_a_bad_one_names_the_allowed() -> None:
    from pcm_phm.studies.sensor_study import parse_procedure, procedure_label

    assert parse_procedure("all") == (None, False)
    assert parse_procedure("ground_run+zero_trim") == ("ground_run", True)
    assert procedure_label("ground_run", True) == "ground_run+zero_trim"
    for bad in ("hover", "all+trim", "ground_run+zero_trim+x"):
        with pytest.raises(InputError, match="procedures.*zero_trim"):
            parse_procedure(bad)
    with pytest.raises(InputError, match="in_flight"):
        parse_procedure("in_flight", {"ground_run"})
