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
