"""pcm_phm.pcm.prognose_database on synthetic run-to-failure data, its outputs, figures and the CLI."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pcm_phm.errors import InputError
from pcm_phm.pcm import prognose_database
from pcm_phm.pcm.plots import plot_alpha_lambda, plot_prognosis, plot_ra_vs_time
from pcm_phm.prognosis import MeasurementModel, OcclusionModel


def measurement() -> MeasurementModel:
    lev = np.repeat(np.linspace(0, 1.5, 16), 50)
    rng = np.random.default_rng(0)
    return MeasurementModel.fit(lev, 1 + 2 * lev + 0.1 * rng.standard_normal(lev.size), "F")


def database(n: int = 3, seed: int = 1) -> pd.DataFrame:
    """Linear clogging d = t/eol, feature 1 + 2 d + noise, two windows per time, plus one healthy."""
    rng = np.random.default_rng(seed)
    rows = []
    for h in range(n + 1):
        healthy = h == n
        eol = float(rng.uniform(900, 1200))
        for t in np.arange(0.0, 1.1 * eol, 20.0):
            d = 0.0 if healthy else t / eol
            for w in range(2):
                rows.append(
                    dict(history_id=h, time_fh=t, healthy=healthy, occlusion=0.5 * d, degradation=d,
                         eol_fh=np.nan if healthy else eol, rul_fh=(np.nan if healthy else eol - t),
                         window=w, F=1 + 2 * d + 0.1 * rng.standard_normal())
                )  # fmt: skip
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def result():  # type: ignore[no-untyped-def]
    df = database()
    det = {0: 300.0, 1: 350.0, 2: None, 3: 100.0}  # 2 not detected, 3 healthy
    linear = OcclusionModel(measurement(), growth_shape="linear", growth_gsd=2.0)
    return prognose_database(
        df, "F", measurement(), det, hazard_degradation=(0.95, 1.05), n_particles=300, seed=3,
        prediction_dt_fh=10.0, model=linear,
    )  # fmt: skip


def test_predictions_table_and_metrics(result) -> None:  # type: ignore[no-untyped-def]
    p = result.predictions
    for col in (
        "history_id",
        "time_fh",
        "rul_true_fh",
        "rul_mean_fh",
        "rul_median_fh",
        "rul_p05_fh",
        "rul_p95_fh",
    ):
        assert col in p.columns
    assert sorted(p["history_id"].unique()) == [0, 1]  # undetected and healthy are skipped
    assert (p.groupby("history_id")["time_fh"].min() >= pd.Series({0: 300.0, 1: 350.0})).all()
    assert (p["rul_true_fh"] > 0).all()
    assert (p["rul_p05_fh"] <= p["rul_median_fh"]).all() and (
        p["rul_median_fh"] <= p["rul_p95_fh"]
    ).all()
    m = result.metrics
    for key in (
        "ra_mean",
        "cra",
        "alpha_lambda_pass_rate",
        "ph_mean_fh",
        "coverage_50",
        "coverage_90",
        "convergence",
    ):
        assert key in m and np.isfinite(m[key])
    assert m["n_histories_faulty"] == 3 and m["n_histories_prognosed"] == 2
    # linear clogging through a well-known measurement model: accurate predictions
    assert m["ra_mean"] > 0.7
    assert m["coverage_90"] >= m["coverage_50"]
    per = {h["history_id"]: h for h in m["histories"]}
    g = p[p["history_id"] == 0]
    ra = 1 - np.abs(g["rul_true_fh"] - g["rul_median_fh"]) / g["rul_true_fh"]
    assert per[0]["ra_mean"] == pytest.approx(ra.mean())
    # the undetected history 2 is listed, fails α-λ and is uncovered
    assert m["undetected_histories"] == [2] and m["censored_histories"] == []
    passes = sum(h["alpha_lambda_pass"] for h in m["histories"])
    assert m["alpha_lambda_pass_rate"] == pytest.approx(passes / 3)
    assert m["coverage_90_all"] == pytest.approx(
        (per[0]["coverage_90"] + per[1]["coverage_90"] + 0.0) / 3
    )
    inside = (p["rul_p05_fh"] <= p["rul_true_fh"]) & (p["rul_true_fh"] <= p["rul_p95_fh"])
    assert m["coverage_90"] == pytest.approx(inside.mean())  # pooled over issued predictions
    for key in ("ra_mean", "cra", "ph_mean_fh", "coverage_50", "coverage_90", "coverage_90_all"):
        lo, hi = m[f"{key}_ci"]
        assert lo <= m[key] + 1e-12 and m[key] - 1e-12 <= hi, key
    assert m["settings"]["ci_seed"] == 3  # the prognosis seed by default


def test_to_dir_writes_parquet_and_json(result, tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = result.to_dir(tmp_path / "prog")
    back = pd.read_parquet(out / "predictions.parquet")
    pd.testing.assert_frame_equal(back, result.predictions)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["ra_mean"] == pytest.approx(result.metrics["ra_mean"])
    assert not list(out.glob("*.tmp"))


def test_same_seed_same_predictions(result) -> None:  # type: ignore[no-untyped-def]
    again = prognose_database(
        database(), "F", measurement(), {0: 300.0, 1: 350.0}, hazard_degradation=(0.95, 1.05),
        n_particles=300, seed=3, prediction_dt_fh=10.0,
        model=OcclusionModel(measurement(), growth_shape="linear", growth_gsd=2.0),
    )  # fmt: skip
    pd.testing.assert_frame_equal(again.predictions, result.predictions)


def test_missing_column_is_input_error() -> None:
    with pytest.raises(InputError, match="missing"):
        prognose_database(database().drop(columns="eol_fh"), "F", measurement(), {0: 1.0})


def test_figures_have_content(result) -> None:  # type: ignore[no-untyped-def]
    hid, t = sorted(result.distributions)[0]
    dist = result.distributions[(hid, t)]
    assert dist.trajectory_quantiles is not None
    tr = result.tracks[result.tracks["history_id"] == hid]
    fig = plot_prognosis(tr, dist, (0.95, 1.05), 1000.0)
    assert len(fig.axes) == 2 and len(fig.axes[0].lines) >= 3 and len(fig.axes[1].patches) > 0
    fig = plot_ra_vs_time(result.predictions)
    assert len(fig.axes[0].lines) == 3  # two histories and the mean
    fig = plot_alpha_lambda(result.predictions, history_id=hid)
    assert len(fig.axes[0].lines) == 2


def test_cli_prognose_end_to_end(tmp_path) -> None:  # type: ignore[no-untyped-def]
    synthetic = pytest.importorskip("pcm_phm.features.synthetic")
    pytest.importorskip("pcm_phm.detection")
    from pcm_phm.cli import main

    synthetic.write_database(
        tmp_path / "fs",
        synthetic.synthetic_fs_records(1, levels=11, per_level=20),
        "feature-selection",
        seed=1,
    )
    synthetic.write_database(
        tmp_path / "test",
        synthetic.synthetic_test_records(2, histories=2, healthy_histories=1, step_fh=25.0),
        "testing",
        seed=2,
    )
    out = tmp_path / "out"
    argv = [
        "prognose",
        "--fs-db",
        str(tmp_path / "fs"),
        "--test-db",
        str(tmp_path / "test"),
        "--feature",
        "F_co",
        "--out",
        str(out),
        "--particles",
        "200",
    ]
    assert main(argv) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["n_histories_faulty"] == 2 and metrics["feature"] == "F_co"
    assert (out / "figures" / "prognosis.png").stat().st_size > 1000
    assert main([*argv[:5], "--feature", "nope", "--out", str(tmp_path / "bad")]) == 2
    assert (
        main(
            [
                "prognose",
                "--fs-db",
                str(tmp_path / "none"),
                "--test-db",
                str(tmp_path / "test"),
                "--feature",
                "F_co",
                "--out",
                str(tmp_path / "bad2"),
            ]
        )
        == 2
    )
    assert not (tmp_path / "bad").exists() and not (tmp_path / "bad2").exists()


def test_critical_threshold_narrower_than_zone_and_bad_name() -> None:
    df = database(2, seed=4)
    det = {0: 300.0, 1: 300.0}
    linear = OcclusionModel(measurement(), growth_shape="linear", growth_gsd=2.0)
    width = {}
    for thr in ("critical", "zone"):
        r = prognose_database(
            df, "F", measurement(), det, hazard_degradation=(0.8, 1.2), n_particles=300, seed=1,
            prediction_dt_fh=10.0, model=linear, threshold=thr,
        )  # fmt: skip
        assert r.metrics["settings"]["threshold"] == thr
        p = r.predictions
        width[thr] = float(np.median(p["rul_p95_fh"] - p["rul_p05_fh"]))
    # a ±20 % threshold band on a linear degradation adds ≈ ±0.2·eol of ToE spread
    assert width["critical"] < 0.7 * width["zone"]
    with pytest.raises(InputError):
        prognose_database(df, "F", measurement(), det, threshold="sharp")


def test_covariates_adjust_testing_records() -> None:
    """A condition shift of the testing feature is removed by the covariate-conditioned model
    (the covariate is the model's input): mean RA over 4 filter seeds (1000 particles; one seed's
    RA spreads ± 0.05 with 300) above 0.7 and well above the same model without covariates."""
    rng = np.random.default_rng(2)
    lev = np.repeat(np.linspace(0, 1.5, 16), 60)
    c = rng.normal(0.0, 1.0, lev.size)
    z_fs = 1 + 2 * lev + 0.5 * c + 0.1 * rng.standard_normal(lev.size)
    mm = MeasurementModel.fit(
        lev, z_fs, "F", covariates={"c": c}, covariate_terms=(("linear", "c"),)
    )
    plain = MeasurementModel.fit(lev, z_fs, "F")
    df = database(1, seed=5)
    df["c"] = rng.normal(0.0, 1.0, len(df))
    df["F"] = df["F"] + 0.5 * df["c"]
    det = {0: 300.0}
    ra: dict[str, list[float]] = {"covariates": [], "plain": []}
    for name, model in (("covariates", mm), ("plain", plain)):
        for seed in range(4):
            r = prognose_database(
                df, "F", model, det, hazard_degradation=(0.95, 1.05), n_particles=1000,
                seed=seed, model=OcclusionModel(model, growth_shape="linear", growth_gsd=2.0),
                tune_noise=False,  # this test is about the covariate adjustment alone
                prediction_dt_fh=10.0,  # half the database's 20 fh step, as the default's rule
            )  # fmt: skip
            ra[name].append(r.metrics["ra_mean"])
    assert np.mean(ra["covariates"]) > 0.7
    assert np.mean(ra["covariates"]) > np.mean(ra["plain"]) + 0.15
    with pytest.raises(InputError):
        prognose_database(df.drop(columns="c"), "F", mm, det)


def test_history_inputs_carry_the_per_time_condition_shifts() -> None:
    """history_measurements with the adjustment: the same times, records and inputs as without
    it, each time's inputs carrying the shifts one call per time gives (computed in one call
    over the history: each record's own covariates only)."""
    from pcm_phm.pcm import history_measurements

    rng = np.random.default_rng(3)
    lev = np.repeat(np.linspace(0, 1.5, 16), 60)
    c = rng.normal(0.0, 1.0, lev.size)
    z_fs = 1 + 2 * lev + 0.5 * c + 0.1 * rng.standard_normal(lev.size)
    terms = (("linear", "c"), ("log", "q"))
    cov = {"c": c, "q": np.exp(rng.normal(0.0, 0.3, lev.size))}
    mm = MeasurementModel.fit(lev, z_fs, "F", covariates=cov, covariate_terms=terms)
    adj = mm.covariates
    assert adj is not None
    df = database(1, seed=6)
    df = df.loc[df["history_id"] == 0].sample(frac=1.0, random_state=0)  # rows out of order
    df["c"] = rng.normal(0.0, 1.0, len(df))
    df["q"] = np.where(rng.random(len(df)) < 0.05, -1.0, 1.0)  # a few not under the log
    df.loc[df.index[:7], "F"] = np.nan
    plain = history_measurements(df, "F", ("c", "q"))
    fast = history_measurements(df, "F", ("c", "q"), adj)
    np.testing.assert_array_equal(fast.times, plain.times)
    assert len(fast.inputs) == len(plain.inputs) == plain.times.size
    for za, zb, ua, ub in zip(fast.records, plain.records, fast.inputs, plain.inputs, strict=True):
        assert ua is not None and ub is not None and set(ua) == set(ub) == {"c", "q"}
        np.testing.assert_array_equal(za, zb)
        for col in ub:
            np.testing.assert_array_equal(ua[col], ub[col])
        np.testing.assert_array_equal(adj.shift(ua), adj.shift(dict(ub)))
        np.testing.assert_array_equal(mm.adjust(za, ua), mm.adjust(zb, ub))


def test_kept_projections_are_in_degradation_units(result) -> None:  # type: ignore[no-untyped-def]
    """The figures' projections: state 0 of the kept quantiles is the degradation d, which starts
    near the filter's estimate at the prediction time and grows (concave clogging law)."""
    longest = 0
    for (hid, t), dist in result.distributions.items():
        q = dist.trajectory_quantiles
        assert q is not None
        lo, med, hi = q[0, :, 0], q[1, :, 0], q[2, :, 0]
        assert np.all(lo <= med + 1e-12) and np.all(med <= hi + 1e-12)
        before = med < 0.95  # later quantiles are over the particles that have not failed yet
        assert np.all(np.diff(med[before]) >= -1e-9)
        longest = max(longest, int(before.sum()))
        row = result.predictions[
            (result.predictions["history_id"] == hid) & (result.predictions["time_fh"] == t)
        ]
        d_now = float(row["degradation_est"].iloc[0])
        assert d_now - 0.05 <= med[0] <= d_now + 0.2
    assert longest >= 3


def test_detection_at_or_after_eol_is_undetected() -> None:
    df = database(2, seed=5)
    eol = df.groupby("history_id")["eol_fh"].first()
    late = float(df.loc[df["history_id"] == 1, "time_fh"].max())  # last record, after EoL
    res = prognose_database(
        df, "F", measurement(), {0: 300.0, 1: late}, hazard_degradation=(0.95, 1.05),
        n_particles=100, seed=2, prediction_dt_fh=20.0, ci_seed=9,
        model=OcclusionModel(measurement(), growth_shape="linear", growth_gsd=2.0),
    )  # fmt: skip
    m = res.metrics
    assert late >= eol[1]
    assert m["undetected_histories"] == [1] and m["n_histories_prognosed"] == 1
    assert m["alpha_lambda_pass_rate"] <= 0.5  # history 1 fails whatever history 0 does
    assert m["coverage_90_all"] == pytest.approx(m["histories"][0]["coverage_90"] / 2)
    assert m["settings"]["ci_seed"] == 9


def test_end_of_life_probability_columns(result) -> None:  # type: ignore[no-untyped-def]
    """P(RUL <= h) columns (issue 12): monotone in h, consistent with the percentiles."""
    from pcm_phm.pcm import EOL_HORIZONS_FH, eol_probability_column

    p = result.predictions
    cols = [eol_probability_column(h) for h in EOL_HORIZONS_FH]
    probs = p[cols].to_numpy(dtype=float)
    assert ((probs >= 0) & (probs <= 1)).all()
    assert (np.diff(probs, axis=1) >= 0).all()
    for h, col in zip(EOL_HORIZONS_FH, cols, strict=True):
        # the 5th percentile at or below h <=> at least 5 % of the mass at or below h
        below = p["rul_p05_fh"].to_numpy(dtype=float) <= h
        assert (p.loc[below, col] >= 0.05 - 1e-9).all()
        assert (p.loc[~below, col] < 0.05 + 1e-9).all()


def test_units_critical_spread_widens_the_critical_threshold() -> None:
    """Each unit fails at its own critical occlusion, unknown to the monitor: the "critical"
    threshold becomes uniform with the units' mean and std, and the RUL intervals widen."""
    df = database(2, seed=3)
    det = {0: 300.0, 1: 300.0}
    linear = OcclusionModel(measurement(), growth_shape="linear", growth_gsd=2.0)
    width = {}
    for sd in (0.0, 0.02):
        r = prognose_database(
            df, "F", measurement(), det, hazard_degradation=(0.8, 1.2), n_particles=300, seed=1,
            prediction_dt_fh=10.0, model=linear, critical_spread=(1.0, sd),
        )  # fmt: skip
        lo, hi = r.metrics["settings"]["hazard_degradation"]
        if sd == 0:
            assert lo == hi == 1.0
        else:
            assert (lo, hi) == pytest.approx((1 - 3**0.5 * sd, 1 + 3**0.5 * sd))
        p = r.predictions
        width[sd] = float(np.median(p["rul_p95_fh"] - p["rul_p05_fh"]))
    assert width[0.02] > 1.05 * width[0.0]


def test_pipeline_locks_out_records_outside_the_oil_temperature_window() -> None:
    """A healthy unit's cold-start records (−40 °C, where the features are not valid) would raise
    a false alarm; the pipeline leaves them out of detection and prognosis and counts them."""
    from pcm_phm.pipeline import Pipeline, PipelineConfig

    rng = np.random.default_rng(7)
    lev = np.repeat(np.linspace(0, 1.5, 16), 50)
    fs = pd.DataFrame({"degradation": lev, "occlusion": 0.6 * lev, "t_oil_c": 45.0,
                       "F": 1 + 2 * lev + 0.1 * rng.standard_normal(lev.size)})  # fmt: skip
    fleet = database(2, seed=4).assign(t_oil_c=45.0)
    healthy = fleet["healthy"].astype(bool)
    cold = healthy & (fleet["time_fh"] >= 400.0) & (fleet["time_fh"] < 600.0)  # a cold spell
    fleet.loc[cold, "t_oil_c"] = -40.0
    fleet.loc[cold, "F"] = 5.0  # what a cold record of a new filter may read
    runs = {}
    for window in ((0.0, 90.0), None):
        cfg = PipelineConfig(particles=200, covariates=False, oil_temperature_window_c=window)
        runs[window] = Pipeline(fs, "F", (0.95, 1.05), None, cfg).run(fleet)
    gated, open_ = runs[(0.0, 90.0)].summary(), runs[None].summary()
    assert gated["records_locked_out"] == int(cold.sum()) > 0 and open_["records_locked_out"] == 0
    assert gated["n_false_alarms"] == 0 and open_["n_false_alarms"] == 1
    with pytest.raises(InputError, match="oil_temperature_window_c"):
        PipelineConfig(oil_temperature_window_c=(90.0, 0.0))
