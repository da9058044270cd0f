"""Covariate-conditioned measurement model: fit recovers the coefficients, JSON keeps them."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pcm_phm.errors import InputError
from pcm_phm.prognosis import CovariateAdjustment, HazardZone, MeasurementModel, OcclusionModel

LIMIT = 10.0
BETA_Q, BETA_T = 0.4, -0.01


def _records(rng: np.random.Generator, n_per_level: int = 300) -> pd.DataFrame:
    """Bounded feature z = L − exp(a(d) + β_q ln q + β_T T + e): gap shrinks with d."""
    d = np.repeat(np.linspace(0.0, 1.0, 6), n_per_level)
    q = np.exp(rng.normal(np.log(2e-4), 0.5, d.size))  # [m^3/s]
    t = rng.uniform(20.0, 80.0, d.size)  # [degC]
    y = 1.0 - 1.5 * d + BETA_Q * np.log(q) + BETA_T * t + 0.02 * rng.standard_normal(d.size)
    return pd.DataFrame({"d": d, "z": LIMIT - np.exp(y), "q_m3s": q, "t_c": t})


TERMS = (("log", "q_m3s"), ("linear", "t_c"))


def test_fit_recovers_coefficients_and_removes_condition_scatter() -> None:
    df = _records(np.random.default_rng(1))
    plain = MeasurementModel.fit(df["d"], df["z"], "F")
    mm = MeasurementModel.fit(df["d"], df["z"], "F", covariates=df, covariate_terms=TERMS)
    assert mm.covariates is not None and mm.limit is not None
    beta = mm.covariates.coefficients
    assert beta[0] == pytest.approx(BETA_Q, abs=0.02)
    assert beta[1] == pytest.approx(BETA_T, abs=0.002)
    # relative spread of the adjusted table ≈ the 2 % record noise, far below the raw one
    gap = np.abs(mm.limit - mm.mean)
    assert np.all(mm.std / gap < 0.03)
    assert np.all(plain.std / np.abs(plain.limit - plain.mean) > 0.1)  # type: ignore[operator]
    # a record at the reference condition is left (almost) unchanged
    ref = {"q_m3s": np.exp([mm.covariates.centres[0]]), "t_c": [mm.covariates.centres[1]]}
    assert mm.adjust([7.0], ref)[0] == pytest.approx(7.0, rel=1e-12)


def test_adjustment_json_roundtrip_and_missing_column(tmp_path) -> None:  # type: ignore[no-untyped-def]
    df = _records(np.random.default_rng(2), 100)
    mm = MeasurementModel.fit(df["d"], df["z"], "F", covariates=df, covariate_terms=TERMS)
    mm.save(tmp_path / "mm.json")
    back = MeasurementModel.load(tmp_path / "mm.json")
    assert back.covariates is not None
    np.testing.assert_allclose(back.adjust(df["z"], df), mm.adjust(df["z"], df), rtol=1e-12)
    with pytest.raises(InputError):
        mm.adjust(df["z"], df.drop(columns="t_c"))
    with pytest.raises(InputError):
        CovariateAdjustment((("cube", "q_m3s"),), np.zeros(1), np.zeros(1))


def test_unbounded_feature_adjusted_additively() -> None:
    rng = np.random.default_rng(3)
    d = np.repeat(np.linspace(0.0, 1.0, 5), 200)
    c = rng.normal(0.0, 1.0, d.size)
    z = 2.0 * d + 0.5 * c + 0.01 * rng.standard_normal(d.size)  # spread independent of level
    mm = MeasurementModel.fit(d, z, "G", covariates={"c": c}, covariate_terms=(("linear", "c"),))
    assert mm.limit is None and mm.covariates is not None
    assert mm.covariates.coefficients[0] == pytest.approx(0.5, abs=0.01)
    np.testing.assert_allclose(mm.std, 0.01, rtol=0.25)


def test_operating_condition_enters_the_model_as_inputs() -> None:
    """The occlusion model reads the covariates as inputs u: each record is compared with the
    prediction at its own condition, the same likelihood as the record brought to the reference
    condition; the predicted measurement at u inverts the adjustment."""
    df = _records(np.random.default_rng(4), 100)
    mm = MeasurementModel.fit(df["d"], df["z"], "F", covariates=df, covariate_terms=TERMS)
    m = OcclusionModel(mm, HazardZone(0.9, 1.1), unit_bias_std=0.5, offset_bias_std=0.3)
    assert m.inputs == ("q_m3s", "t_c") and m.outputs == ("F",)
    from pcm_phm.prognosis import KernelRandom

    x = m.initial(50, KernelRandom(0))
    rec = df.iloc[:3]
    u = {c: rec[c].to_numpy() for c in m.inputs}
    z = rec["z"].to_numpy()
    np.testing.assert_allclose(
        m.log_likelihood(x, z, u), m.log_likelihood(x, float(np.mean(mm.adjust(z, u)))), rtol=1e-12
    )
    assert not np.allclose(m.log_likelihood(x, z, u), m.log_likelihood(x, z))
    one = {c: rec[c].to_numpy()[:1] for c in m.inputs}
    z_ref = m.output(x)[0]
    np.testing.assert_allclose(mm.adjust(m.output(x, one)[0], one), z_ref, rtol=1e-10)
    with pytest.raises(InputError, match="covariate_terms"):
        MeasurementModel.fit(df["d"], df["z"], "F", covariates=df)


def test_an_adjustment_that_flattens_the_table_falls_back_to_the_plain_one() -> None:
    """A covariate whose level means follow the degradation (as an oil temperature would if
    the levels had been simulated at different temperatures) while inside a level it drives the
    feature the other way: the within-level fit removes more than the covariate's share and the
    adjusted table loses its change, so the fit warns and keeps the plain table, which keeps the
    raw records' direction (MIN_ADJUSTED_SPAN). Without that coupling the adjustment is used."""
    import warnings

    from pcm_phm.prognosis.measurement import MIN_ADJUSTED_SPAN

    rng = np.random.default_rng(5)
    d = np.repeat(np.linspace(0.0, 1.0, 6), 40)
    limit, g0 = 10.0, 8.0
    for coupled, expect_plain in ((True, True), (False, False)):
        x = (25.0 * d if coupled else 0.0) + rng.normal(0.0, 1.0, d.size)
        gap = g0 * (1.0 - 0.5 * d) * np.exp(-0.05 * x * (1.0 if coupled else 0.0) + 0.02 * x)
        z = limit - gap * np.exp(rng.normal(0.0, 0.01, d.size))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            m = MeasurementModel.fit(
                d, z, "f", covariates={"x": x}, covariate_terms=[("linear", "x")]
            )
        plain = MeasurementModel.fit(d, z, "f")
        if expect_plain:
            assert any("fitted without covariates" in str(w.message) for w in caught)
            assert m.covariates is None and np.array_equal(m.mean, plain.mean)
        else:
            assert not caught and m.covariates is not None
            assert np.ptp(m.mean) >= MIN_ADJUSTED_SPAN * np.ptp(plain.mean)


def test_record_conditions_carry_the_per_time_shifts() -> None:
    """RecordConditions.split computes every record's shift in one call: the same numbers as one
    call per time on plain mappings, and the model's likelihood, output and adjustment read them
    unchanged (bit for bit); an adjustment that did not make them recomputes its own."""
    from pcm_phm.prognosis import KernelRandom, RecordConditions

    df = _records(np.random.default_rng(5), 40)
    mm = MeasurementModel.fit(df["d"], df["z"], "F", covariates=df, covariate_terms=TERMS)
    adj = mm.covariates
    assert adj is not None
    m = OcclusionModel(mm, HazardZone(0.9, 1.1), unit_bias_std=0.5, offset_bias_std=0.3)
    x = m.initial(50, KernelRandom(0))
    cuts = np.array([3, 4, 9, 17, 30])  # times of 3, 1, 5, 8, 13 and the rest of the records
    cols = {c: df[c].to_numpy() for c in m.inputs}
    parts = RecordConditions.split(cols, adj, cuts)
    z_parts = np.split(df["z"].to_numpy(), cuts)
    assert len(parts) == cuts.size + 1
    for k, u in enumerate(parts):
        plain = {c: np.split(v, cuts)[k] for c, v in cols.items()}  # the old per-time inputs
        assert dict(u.items()).keys() == plain.keys() and len(u) == len(plain)
        np.testing.assert_array_equal(u["q_m3s"], plain["q_m3s"])
        np.testing.assert_array_equal(adj.shift(u), adj.shift(plain))
        z = z_parts[k]
        np.testing.assert_array_equal(mm.adjust(z, u), mm.adjust(z, plain))
        np.testing.assert_array_equal(m.log_likelihood(x, z, u), m.log_likelihood(x, z, plain))
        for a, b in zip(m.output(x, u, z.size), m.output(x, plain, z.size), strict=True):
            np.testing.assert_array_equal(a, b)
    other = CovariateAdjustment(adj.terms, 2.0 * adj.coefficients, adj.centres)
    np.testing.assert_array_equal(other.shift(parts[0]), other.shift(dict(parts[0].items())))
    assert not parts[0].shift.flags.writeable
