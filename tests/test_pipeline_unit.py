"""pcm_phm.pipeline on a tiny database: the settings refuse bad values by name, each step is the
function it wraps, ``run`` is the steps in order, and the result writes the study layout."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from pcm_phm.detection import run_detection
from pcm_phm.errors import InputError
from pcm_phm.pipeline import POPULATION_WEIGHT, FleetResult, Pipeline, PipelineConfig

HAZARD = (0.95, 1.05)
FAST = PipelineConfig(particles=200, covariates=False)


def _features(seed: int = 7) -> pd.DataFrame:
    """Feature-selection records: F = 1 + 2 d + noise at 16 degradation levels, 50 each."""
    rng = np.random.default_rng(seed)
    lev = np.repeat(np.linspace(0, 1.5, 16), 50)
    return pd.DataFrame({"degradation": lev, "occlusion": 0.6 * lev, "t_oil_c": 45.0,
                         "F": 1 + 2 * lev + 0.1 * rng.standard_normal(lev.size)})  # fmt: skip


def _fleet(n: int = 2, seed: int = 4) -> pd.DataFrame:
    """``n`` failing histories clogging linearly (d = t/EoL, EoL 900-1200 fh) and one healthy,
    two windows every 20 fh, the feature read at 45 °C (tests/test_pcm_prognosis.py's database)."""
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
                         window=w, t_oil_c=45.0, F=1 + 2 * d + 0.1 * rng.standard_normal())
                )  # fmt: skip
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def fleet() -> pd.DataFrame:
    df = _fleet()
    cold = df["healthy"].astype(bool) & df["time_fh"].between(400.0, 580.0)
    return df.assign(t_oil_c=np.where(cold, -40.0, df["t_oil_c"]))  # a cold spell, locked out


@pytest.fixture(scope="module")
def chain() -> Pipeline:
    return Pipeline(_features(), "F", HAZARD, None, FAST)


@pytest.fixture(scope="module")
def ran(chain: Pipeline, fleet: pd.DataFrame) -> tuple[FleetResult, list[str]]:
    steps: list[str] = []

    def step(name: str, fn: Any) -> Any:
        steps.append(name)
        return fn()

    return chain.run(fleet, step=step), steps


# --------------------------------------------------------------------------------------------
# Settings
# --------------------------------------------------------------------------------------------


def test_default_settings() -> None:
    c = PipelineConfig()
    assert (c.detector, c.particles, c.seed, c.method, c.threshold) == (
        "ninety_ninety", 1000, 0, "first_passage", "critical",
    )  # fmt: skip
    assert c.population_weight == POPULATION_WEIGHT and c.oil_temperature_window_c == (0.0, 90.0)
    assert Pipeline.STEPS == ("measurement_model", "detection", "prognosis", "baselines")
    # the edges of the allowed ranges are allowed
    PipelineConfig(particles=2, seed=0, population_weight=0, oil_temperature_window_c=None)
    PipelineConfig(population_weight=1.0, method="orchard", threshold="zone")


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("particles", 1), ("particles", 100.0), ("particles", True), ("particles", "500"),
        ("seed", -1), ("seed", 1.5), ("seed", False),
        ("method", "kalman"), ("threshold", "soft"), ("detector", "cusum_typo"),
        ("population_weight", -0.1), ("population_weight", 1.5), ("population_weight", True),
        ("population_weight", "0.5"),
        ("oil_temperature_window_c", (90.0, 0.0)), ("oil_temperature_window_c", (40.0, 40.0)),
        ("oil_temperature_window_c", (40.0,)),
    ],
)  # fmt: skip
def test_a_bad_setting_names_its_field(field: str, value: Any) -> None:
    with pytest.raises(InputError) as err:
        PipelineConfig(**{field: value})
    assert err.value.field == field and err.value.value == value


def test_settings_from_a_study_configuration() -> None:
    cfg = {"study": {"seed": 3}, "detection": {"detector": "ninety_ninety"},
           "prognosis": {"particles": 50, "method": "orchard"}}  # fmt: skip
    assert PipelineConfig.from_study(cfg) == PipelineConfig(particles=50, seed=3, method="orchard")
    cfg["prognosis"]["particles"] = 1
    with pytest.raises(InputError) as err:
        PipelineConfig.from_study(cfg)
    assert err.value.field == "config.prognosis.particles"  # the TOML key it came from


def test_a_feature_the_records_do_not_have() -> None:
    with pytest.raises(InputError) as err:
        Pipeline(_features(), "F_co")
    assert err.value.field == "feature" and "'F'" in str(err.value)


# --------------------------------------------------------------------------------------------
# Steps
# --------------------------------------------------------------------------------------------


def test_locked_out_is_the_closed_oil_temperature_window(chain: Pipeline) -> None:
    t = pd.DataFrame({"t_oil_c": [-40.0, 0.0, 45.0, 90.0, 90.5, np.nan]})
    assert chain.locked_out(t).tolist() == [True, False, False, False, True, True]
    assert chain.untrusted(t).tolist() == [False] * 6  # no validator
    assert chain.locked_out(t.rename(columns={"t_oil_c": "t"})).tolist() == [False] * 6
    open_ = Pipeline(_features(), "F", config=PipelineConfig(oil_temperature_window_c=None))
    assert not open_.locked_out(t).any()
    assert chain.locked_out(t.iloc[:0]).shape == (0,)


def test_measurement_model_is_fitted_once(chain: Pipeline) -> None:
    mm = chain.measurement_model
    assert chain.measurement_model is mm
    # F = 1 + 2 d: the fitted mean curve recovers the line
    assert mm.mean == pytest.approx(1 + 2 * mm.degradation, abs=0.05)


def test_detect_is_the_detector_on_the_kept_records(chain: Pipeline, fleet: pd.DataFrame) -> None:
    det = chain.detect(fleet)
    kept = fleet[(fleet["t_oil_c"] >= 0.0) & (fleet["t_oil_c"] <= 90.0)]
    assert len(kept) < len(fleet)
    direct = run_detection(_features(), kept, "F", "ninety_ninety")
    pd.testing.assert_frame_equal(det.per_history, direct.per_history)
    per = det.per_history.set_index("history_id")
    assert sorted(per.index) == [0, 1, 2]
    failing = per[~per["healthy"].astype(bool)]
    assert (failing["detection_time_fh"] < failing["eol_fh"]).all()  # both found before EoL
    assert not np.isfinite(per.loc[2, "detection_time_fh"])  # the cold spell is out
    # a cold record reads high on a new filter: locked out, it raises no alarm; let in, it does
    loud = fleet.assign(F=np.where(fleet["t_oil_c"] < 0, 5.0, fleet["F"]))
    cfg = PipelineConfig(particles=200, covariates=False, oil_temperature_window_c=None)
    open_ = Pipeline(_features(), "F", HAZARD, None, cfg)
    first_alarm = {
        name: c.detect(loud).per_history.set_index("history_id").loc[2, "detection_time_fh"]
        for name, c in (("gated", chain), ("open", open_))
    }
    assert not np.isfinite(first_alarm["gated"])
    assert 400.0 <= first_alarm["open"] <= 580.0  # during the cold spell


def test_a_prognosis_needs_the_hazard_zone(fleet: pd.DataFrame) -> None:
    no_hazard = Pipeline(_features(), "F", config=FAST)
    det = no_hazard.detect(fleet)  # detection alone does not need it
    with pytest.raises(InputError) as err:
        no_hazard.prognose(fleet, det)
    assert err.value.field == "hazard"


def test_run_is_the_steps_in_order(
    chain: Pipeline, fleet: pd.DataFrame, ran: tuple[FleetResult, list[str]]
) -> None:
    res, steps = ran
    assert steps == ["detection", "prognosis"]  # no training fleet: no baselines
    assert res.feature == "F" and res.hazard == HAZARD and res.baselines == {}
    assert res.measurement_model is chain.measurement_model
    pd.testing.assert_frame_equal(res.detection.per_history, chain.detect(fleet).per_history)
    again = chain.prognose(fleet, res.detection)
    pd.testing.assert_frame_equal(res.prognosis.predictions, again.predictions)
    p = res.prognosis.predictions
    assert sorted(p["history_id"].unique()) == [0, 1]  # the healthy history is not prognosed
    assert (p["rul_true_fh"] > 0).all()


def test_summary_is_the_prognosis_metrics_and_the_detection(
    fleet: pd.DataFrame, ran: tuple[FleetResult, list[str]]
) -> None:
    res, _ = ran
    s = res.summary()
    cold = int((fleet["t_oil_c"] < 0).sum())
    assert s["records_locked_out"] == cold == 20  # 400..580 fh, two windows
    assert "records_untrusted" not in s and "baselines" not in s
    assert "settings" not in s and "histories" not in s
    assert s["n_failing"] == 2 and s["n_detected"] == 2 and s["n_false_alarms"] == 0
    assert s["n_histories_prognosed"] == 2 and s["n_histories_faulty"] == 2
    for k, v in res.prognosis.metrics.items():
        if k not in ("settings", "histories", "undetected_histories"):
            assert s[k] == v or (v != v and s[k] != s[k]), k  # NaN is NaN
    per = res.prognosis.metrics["histories"]
    assert [h["history_id"] for h in per] == [0, 1]
    assert s["ra_lambda"] == pytest.approx(np.mean([h["ra_lambda"] for h in per]))
    assert 0.0 <= s["coverage_90"] <= 1.0


def test_write_the_study_layout(ran: tuple[FleetResult, list[str]], tmp_path: Path) -> None:
    res, _ = ran
    res.write(tmp_path / "out", tmp_path / "figures")
    det = json.loads((tmp_path / "out" / "detection_F.json").read_text())
    assert det["n_detected"] == 2 and det["records_locked_out"] == 20
    pdir = tmp_path / "out" / "prognosis_F"
    for name in ("predictions.parquet", "tracks.parquet", "metrics.json", "measurement_model.json"):
        assert (pdir / name).stat().st_size > 0, name
    assert not (pdir / "baselines.parquet").exists()
    back = pd.read_parquet(pdir / "predictions.parquet")
    pd.testing.assert_frame_equal(back, res.prognosis.predictions, check_dtype=False)
    for name in ("detection_F", "ra_time_F", "alpha_lambda_F", "prognosis_F"):
        assert (tmp_path / "figures" / f"{name}.png").stat().st_size > 1000, name


def test_a_training_fleet_adds_the_baselines(chain: Pipeline, fleet: pd.DataFrame) -> None:
    training = _fleet(3, seed=9)  # another run-to-failure fleet
    steps: list[str] = []
    res = chain.run(fleet, training=training, step=lambda n, fn: steps.append(n) or fn())
    assert steps == ["detection", "prognosis", "baselines"]
    assert set(res.baselines) == {"population_mean", "population_median", "similarity",
                                  "exponential", "particle_filter"}  # fmt: skip
    rows = res.prognosis.predictions[["history_id", "time_fh"]].reset_index(drop=True)
    assert set(res.baseline_predictions) == set(res.baselines)
    for name, table in res.baseline_predictions.items():
        # every baseline predicts at the method's rows
        pd.testing.assert_frame_equal(
            table[["history_id", "time_fh"]].reset_index(drop=True), rows, check_dtype=False
        )
        assert name in res.baselines
    s = res.summary()
    assert s["baselines"]["population_mean"]["n_histories_prognosed"] == 2
