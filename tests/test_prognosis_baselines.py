"""Baseline RUL predictors: analytic cases, a known speed recovered, causality on a fleet."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pcm_phm.errors import InputError
from pcm_phm.pcm.baselines import BASELINES, TrainingSet, fleet_baselines, indicator
from pcm_phm.prognosis import MeasurementModel
from pcm_phm.prognosis.baselines import CurveTemplates, population_rul, similarity_distributions


def test_population_life_minus_age() -> None:
    lives = [800.0, 1000.0, 1600.0]
    assert population_rul(lives, [0.0, 500.0, 5000.0]).tolist() == [1133.3333333333333,
                                                                     633.3333333333333, 0.0]  # fmt: skip
    assert population_rul(lives, [100.0], "median").tolist() == [900.0]
    with pytest.raises(InputError, match="statistic"):
        population_rul(lives, [0.0], "mode")
    with pytest.raises(InputError, match="lives"):
        population_rul([np.nan], [0.0])


def _curves(lives: list[float], step: float = 10.0):
    return [
        (np.arange(0.0, life, step), (np.arange(0.0, life, step) / life) ** 2, life)
        for life in lives
    ]


def test_templates_close_at_the_failure_threshold_and_do_not_decrease() -> None:
    rng = np.random.default_rng(0)
    noisy = [(a, y + rng.normal(0, 0.05, y.size), life) for a, y, life in _curves([500.0, 900.0])]
    tpl = CurveTemplates.from_curves(noisy, failure=1.0)
    assert np.all(np.diff(tpl.values, axis=1) >= -1e-12)
    k = np.array([0, 1])
    assert tpl.level(k, np.array([500.0, 900.0])) == pytest.approx([1.0, 1.0])
    assert tpl.level(k, np.array([1e6, 1e6])) == pytest.approx([1.0, 1.0])  # held past the end


def test_similarity_recovers_the_speed_of_a_unit_that_runs_a_template() -> None:
    """A unit that runs template 1 (life 1000) at speed 1.25 fails at 800: the posterior finds it."""
    rng = np.random.default_rng(1)
    tpl = CurveTemplates.from_curves(_curves([600.0, 1000.0, 1500.0]), failure=1.0, smooth=1)
    t = np.arange(0.0, 600.0, 10.0)
    z = (1.25 * t / 1000.0) ** 2 + rng.normal(0.0, 0.01, t.size)
    dists = similarity_distributions(
        tpl.level, tpl.lives, t, z, 0.0, [300.0, 590.0], sigma_a=0.01, log_speed_std=0.5
    )
    for d, tp in zip(dists, (300.0, 590.0), strict=True):
        assert d.median == pytest.approx(800.0 - tp, rel=0.05)
        assert d.prob_in(0.8 * (800.0 - tp), 1.2 * (800.0 - tp)) > 0.9
    # the pairs already failed before the prediction carry no weight: the unit is running
    assert np.all(dists[1].samples >= 0.0)


def _fleet(seed: int, lives: list[float], first_id: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    rows = []
    for i, life in enumerate(lives):
        for t in np.arange(0.0, life + 100.0, 25.0):
            d = (t / life) ** 2
            for _ in range(2):
                rows.append((first_id + i, t, False, life, d + rng.normal(0.0, 0.03)))
    return pd.DataFrame(rows, columns=["history_id", "time_fh", "healthy", "eol_fh", "F"])


def _mm() -> MeasurementModel:
    d = np.linspace(0.0, 1.5, 16)
    return MeasurementModel(degradation=d, mean=d.copy(), std=np.full(d.size, 0.03), feature="F")


def _predictions(records: pd.DataFrame, t_det: float) -> pd.DataFrame:
    rows = []
    for hid, g in records.groupby("history_id"):
        eol = float(g["eol_fh"].iloc[0])
        for t in np.unique(g["time_fh"]):
            if t_det <= t < eol:
                rows.append((hid, t, eol - t, t_det, eol))
    return pd.DataFrame(
        rows, columns=["history_id", "time_fh", "rul_true_fh", "detection_time_fh", "eol_fh"]
    )


def test_fleet_baselines_are_causal_and_learn_from_the_training_fleet() -> None:
    mm = _mm()
    train = TrainingSet.from_records(_fleet(0, [700.0, 900.0, 1000.0, 1200.0, 1400.0]), "F", mm)
    test = _fleet(1, [1000.0], first_id=50)
    pred = _predictions(test, 300.0)
    tables = fleet_baselines(pred, test, train, "F", mm, horizon_fh=1e4)
    assert set(tables) == set(BASELINES)
    for name, tab in tables.items():
        assert len(tab) == len(pred) and (tab["time_fh"].to_numpy() == pred["time_fh"]).all(), name
    pop = tables["population_mean"]
    assert pop["rul_median_fh"].to_numpy() == pytest.approx(1040.0 - pred["time_fh"].to_numpy())
    sim = tables["similarity"]
    late = sim["time_fh"] >= 500.0
    assert np.abs(sim["ra"][late]).mean() > 0.85  # the unit runs the 1000-h template
    assert (sim["rul_p05_fh"] <= sim["rul_median_fh"]).all()
    assert (sim["rul_median_fh"] <= sim["rul_p95_fh"]).all()
    # nothing at t reads a record after t: the same rows from the records up to t alone
    cut = 600.0
    short = fleet_baselines(pred[pred["time_fh"] <= cut], test[test["time_fh"] <= cut], train,
                            "F", mm, horizon_fh=1e4)  # fmt: skip
    for name in BASELINES:
        full = tables[name][tables[name]["time_fh"] <= cut].reset_index(drop=True)
        pd.testing.assert_frame_equal(full, short[name], check_exact=True)


def test_leave_one_out_excludes_the_unit_from_its_own_training_set() -> None:
    mm = _mm()
    fleet = _fleet(2, [600.0, 1000.0, 1400.0])
    train = TrainingSet.from_records(fleet, "F", mm)
    pred = _predictions(fleet, 100.0)
    loo = fleet_baselines(pred, fleet, train, "F", mm, horizon_fh=1e4, leave_one_out=True)
    pop = loo["population_mean"]
    first = pop[pop["history_id"] == 0].iloc[0]
    assert first["rul_median_fh"] == pytest.approx(1200.0 - first["time_fh"])  # (1000+1400)/2
    hi = indicator(fleet, "F", mm)
    assert set(hi.columns) == {"history_id", "time_fh", "hi"} and hi["hi"].notna().all()


def test_similarity_filter_is_online_and_ordered() -> None:
    from pcm_phm.prognosis.baselines import SimilarityFilter, predict_along

    tpl = CurveTemplates.from_curves(_curves([600.0, 1000.0]), failure=1.0, smooth=1)
    t = np.arange(0.0, 400.0, 10.0)
    z = (t / 900.0) ** 2

    def make() -> SimilarityFilter:
        return SimilarityFilter(tpl.level, tpl.lives, 0.0, sigma_a=0.02)

    batch = predict_along(make(), t, z, [200.0, 390.0])
    flt = make()
    for ti, zi in zip(t[t <= 200.0], z[t <= 200.0], strict=True):
        flt.update(float(ti), float(zi))
    first = flt.predict(200.0)
    assert first.median == batch[0].median and np.allclose(first.weights, batch[0].weights)
    assert flt.log_weights.size == tpl.n_templates * 121  # bounded state: one weight a pair
    with pytest.raises(InputError, match="time order"):
        flt.update(100.0, 0.1)


def test_leaving_one_out_by_dropping_rows_equals_learning_without_it() -> None:
    from pcm_phm.pcm.baselines import _Learnt

    mm = _mm()
    train = TrainingSet.from_records(_fleet(4, [600.0, 800.0, 1000.0, 1300.0]), "F", mm)
    dropped = _Learnt.learn(train).without(2)
    direct = _Learnt.learn(train.without(2))
    assert dropped.noise == pytest.approx(direct.noise, rel=1e-9)
    assert dropped.lives.tolist() == direct.lives.tolist()
    k = np.repeat(np.arange(3, dtype=np.intp), 50)
    u = np.tile(np.linspace(0.0, 1500.0, 50), 3)
    np.testing.assert_allclose(dropped.templates.level(k, u), direct.templates.level(k, u))
