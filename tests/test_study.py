"""The study end to end (quick size): every stage runs and the outputs hold together."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pcm_phm.cli import main
from pcm_phm.study import EVALUATION_SEED_OFFSET

REQUIRED = (
    "ra_mean",
    "detection_degradation_median",
    "false_alarm_rate",
    "alpha_lambda_pass_rate",
    "coverage_90",
)


INTERVALS = (
    "ra_mean",
    "cra",
    "alpha_lambda_pass_rate",
    "coverage_50",
    "coverage_90",
    "ph_mean_fh",
    "detection_degradation_median",
    "detection_rate",
    "false_alarm_rate",
)


def test_quick_study_writes_metrics_for_both_features(quick_study: Path) -> None:
    m = json.loads((quick_study / "metrics.json").read_text())
    for fleet in (m["features"], m["development"]["features"]):
        for feat in ("F_co", "F_AS"):
            for key in REQUIRED:
                assert key in fleet[feat], (feat, key)
            assert 0.0 <= fleet[feat]["false_alarm_rate"] <= 1.0
            for key in INTERVALS:  # every figure with its interval (null when not estimable)
                ci = fleet[feat][f"{key}_ci"]
                assert ci is None or (len(ci) == 2 and ci[0] <= ci[1]), (feat, key, ci)
            assert fleet[feat]["false_alarm_rate_upper95"] >= fleet[feat]["false_alarm_rate"]
            assert isinstance(fleet[feat]["undetected_histories"], list)
    for stage in (
        "feature_selection_database",
        "testing_database",
        "features_and_ranking",
        "development_detection_F_co",
        "development_prognosis_F_co",
        "development_detection_F_AS",
        "development_prognosis_F_AS",
        "evaluation_database",
        "evaluation_detection_F_co",
        "evaluation_prognosis_F_AS",
        "report",
    ):
        assert m["timings_s"][stage] >= 0.0
    stages = list(m["timings_s"])  # the evaluation fleet comes after every development stage
    assert stages.index("evaluation_database") > stages.index("development_prognosis_F_AS")
    assert m["config"]["quick"] is True
    assert 0.8 < m["database"]["phi_crit"] < 1.0


def test_quick_study_beats_the_population_baseline_on_the_same_predictions(
    quick_study: Path,
) -> None:
    """The λ-point headline beside every baseline; numeric floors on both fleets."""
    m = json.loads((quick_study / "metrics.json").read_text())
    for fleet in (m["features"], m["development"]["features"]):
        for feat in ("F_co", "F_AS"):
            s = fleet[feat]
            base = s["baselines"]
            assert set(base) == {"particle_filter", "population_mean", "population_median",
                                 "similarity", "exponential"}  # fmt: skip
            assert s["population_weight"] == 0.25  # pooled: the particle filter alone beside
            for b in base.values():  # the same predictions, the same scoring
                assert b["n_predictions"] == s["n_predictions"]
                assert b["undetected_histories"] == s["undetected_histories"]
            assert s["ra_lambda"] > 0.7, feat
            assert s["ra_lambda"] > base["population_mean"]["ra_lambda"] + 0.1, feat
            assert s["ra_lambda"] > base["exponential"]["ra_lambda"], feat
            lo, hi = s["ra_lambda_ci"]
            assert lo <= s["ra_lambda"] <= hi
            assert base["exponential"]["coverage_90"] is None  # a point predictor
    ph = m["phme20"]  # the quick study never reads the held-out validation runs
    assert "validation" not in ph and {r["split"] for r in ph["runs"]} == {
        "loco:small-0.400", "loco:small-0.425", "loco:large-0.400"}  # fmt: skip
    assert ph["loco"]["method"]["ra_lambda"] > ph["loco"]["baselines"]["population_mean"][
        "ra_lambda"]  # fmt: skip
    html = (quick_study / "report.html").read_text()
    assert 'id="baselines"' in html and "report_baselines.png" in html
    assert (quick_study / "figures" / "report_baselines.png").stat().st_size > 1000
    table = pd.read_parquet(quick_study / "prognosis_F_co" / "baselines.parquet")
    pred = pd.read_parquet(quick_study / "prognosis_F_co" / "predictions.parquet")
    # no inf in a table: the censored part of a RUL distribution is reported at the horizon
    numbers = pred.select_dtypes("number")
    assert np.isfinite(numbers.to_numpy(float)).all()
    assert (pred["rul_p95_fh"] <= 50_000.0).all() and (pred["rul_mean_fh"] <= 50_000.0).all()
    assert not table.isna().any().any()  # every predictor defines every column it carries
    pf = pd.read_parquet(quick_study / "prognosis_F_co" / "particle_filter.parquet")
    assert (
        list(pf.columns) == list(pred.columns)
        and np.isfinite(pf.select_dtypes("number")).all().all()
    )
    for _, g in table.groupby("baseline"):
        assert (
            g[["history_id", "time_fh"]]
            .reset_index(drop=True)
            .equals(pred[["history_id", "time_fh"]].reset_index(drop=True))
        )


def test_two_fleets_own_seeds_and_files(quick_study: Path) -> None:
    m = json.loads((quick_study / "metrics.json").read_text())
    ev, dev = m["fleets"]["evaluation"], m["fleets"]["development"]
    ev_manifest = json.loads((quick_study / "eval-db" / "manifest.json").read_text())
    dev_manifest = json.loads((quick_study / "test-db" / "manifest.json").read_text())
    assert ev_manifest["complete"] is True and ev_manifest["kind"] == "testing"
    assert (
        ev["seed"] == ev_manifest["seed"] == EVALUATION_SEED_OFFSET
        and dev["seed"] == dev_manifest["seed"] == 1
    )
    assert ev["healthy_histories"] == m["config"]["evaluation"]["healthy_histories"]
    assert m["database"]["evaluation_records"] == ev_manifest["n_records"]
    fleets = (
        (quick_study, m["features"]),
        (quick_study / "development", m["development"]["features"]),
    )
    for feat in ("F_co", "F_AS"):
        for folder, fleet in fleets:
            det = json.loads((folder / f"detection_{feat}.json").read_text())
            prog = json.loads((folder / f"prognosis_{feat}" / "metrics.json").read_text())
            assert det["false_alarm_rate_ci"] == fleet[feat]["false_alarm_rate_ci"]
            assert det["n_healthy"] == fleet[feat]["n_healthy"]
            assert prog["ra_mean"] == fleet[feat]["ra_mean"] or prog["ra_mean"] is None
            assert prog["n_histories_faulty"] == fleet[feat]["n_histories_faulty"]
        assert m["features"][feat]["n_healthy"] == ev["healthy_histories"]
        assert m["development"]["features"][feat]["n_healthy"] == dev["healthy_histories"]
        assert (quick_study / "figures" / "development" / f"detection_{feat}.png").is_file()


def test_quick_study_report_and_figures(quick_study: Path) -> None:
    html = (quick_study / "report.html").read_text()
    assert "F_co" in html and "78.2" in html
    assert "Two fleets." in html and "eval-db/" in html
    for name in ("filter_curve.png", "detection_F_co.png", "detection_F_AS.png"):
        assert (quick_study / "figures" / name).stat().st_size > 1000
    ranking = json.loads((quick_study / "ranking.json").read_text())
    assert {r["feature"] for r in ranking} >= {"F_co", "F_AS"}


def test_quick_study_sensor_study(quick_study: Path) -> None:
    """The sensor study ran on the development fleet for every class and feature; the base class
    reproduces the development figures' detection point (same records, same detector)."""
    m = json.loads((quick_study / "metrics.json").read_text())
    ss = json.loads((quick_study / "sensor_study.json").read_text())
    held = json.loads((quick_study / "sensor_evaluation.json").read_text())
    assert m["sensor_study"] == {**ss, "evaluation": held["rows"]} and ss["fleet"] == "development"
    accuracies = m["config"]["sensor_study"]["accuracies_fs"]
    bought = m["config"]["sensor_study"]["classes"]
    assert bought, "the quick study compares a class of transducer too"
    ranges = m["config"]["sensor_study"]["ranges_pa"]
    assert len(ranges) >= 2, "the quick study compares ranges too"
    procs = m["config"]["sensor_study"]["procedures"]
    assert len(procs) >= 2 and any("+zero_trim" in p for p in procs)
    key = ("sensor", "range_pa", "procedure", "feature")
    assert sorted(tuple(r[k] for k in key) for r in ss["rows"]) == sorted(
        [
            (f"{100 * a:g} % FS", 1.0e6, p, f)
            for a in accuracies
            for p in procs
            for f in ("F_co", "F_AS")
        ]
        + [
            (c, rng, p, f)
            for c in bought
            for rng in ranges
            for p in procs
            for f in ("F_co", "F_AS")
        ]
    )
    recs = {r["feature"]: r for r in ss["recommendations"]}
    assert set(recs) == {"F_co", "F_AS"} and all("meets_goals" in r for r in recs.values())
    # each recommendation of a class of transducer ran once on the evaluation fleet, as chosen
    checked = {(r["feature"], r["sensor"], r["range_pa"], r["procedure"]) for r in held["rows"]}
    assert checked == {
        (f, r["sensor"], r["range_pa"], r["procedure"])
        for f, r in recs.items()
        if r["sensor"] in bought
    }
    assert all(
        r["fleet"] == "evaluation" and isinstance(r["ra_lambda"], float) for r in held["rows"]
    )
    for r in ss["rows"]:
        trimmed = 0.0 if r["zero_trim"] else 1.0  # a zero trim removes the unit's offset
        assert r["offset_std_pa"] == pytest.approx(trimmed * 0.5 * r["accuracy_fs"] * r["range_pa"])
        assert r["teb_fs"] >= r["accuracy_fs"] and isinstance(r["ra_lambda"], float)
        if r["sensor_class"]:  # datasheet terms: a total error band beyond the accuracy
            assert r["teb_fs"] > 2 * r["accuracy_fs"]
        base = r["accuracy_fs"] == ss["base_accuracy_fs"] and not r["sensor_class"]
        if base and r["procedure"] == "all":
            assert r["range_pa"] == 1.0e6
            dev = m["development"]["features"][r["feature"]]
            assert r["detection_degradation_median"] == dev["detection_degradation_median"]
    assert m["timings_s"]["sensor_study"] >= 0.0
    assert (quick_study / "figures" / "sensor_study.png").stat().st_size > 1000
    html = (quick_study / "report.html").read_text()
    assert 'id="sensors"' in html and "accuracy [% FS]" in html and "TEB [% FS]" in html
    assert "range [bar]" in html and (
        "cheapest filter ΔP sensor" in html or "no sensor meets" in html
    )


def test_quick_study_temperature_envelope(quick_study: Path) -> None:
    m = json.loads((quick_study / "metrics.json").read_text())
    env = json.loads((quick_study / "temperature_envelope.json").read_text())
    assert env == m["temperature_envelope"] and env["valid_window_c"] == [0.0, 90.0]
    assert {"F_co", "F_AS"} <= set(env["features"])
    assert env["features"]["F_co"]["sensitivity_max_in_window"] < 0.05
    assert env["features"]["F_co"]["temperatures_c"][0] == -40.0
    assert (quick_study / "figures" / "features_vs_temperature.png").stat().st_size > 1000
    assert 'id="envelope"' in (quick_study / "report.html").read_text()


@pytest.mark.slow  # a second quick study on top of the first
def test_rerun_reuses_complete_databases(
    quick_study: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = sorted(p.name for p in (quick_study / "fs-db" / "data").iterdir())
    eval_before = (quick_study / "eval-db" / "manifest.json").read_text()
    assert main(["study", "--quick", "--out", str(quick_study), "--quiet"]) == 0
    m = json.loads((quick_study / "metrics.json").read_text())
    after = sorted(p.name for p in (quick_study / "fs-db" / "data").iterdir())
    assert before == after
    assert (quick_study / "eval-db" / "manifest.json").read_text() == eval_before
    manifest = json.loads((quick_study / "fs-db" / "manifest.json").read_text())
    assert manifest["complete"] is True and m["database"]["fs_records"] == manifest["n_records"]


def test_bad_config_is_a_user_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("[testing]\nhistorys = 3\n")
    assert main(["study", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "config.testing.historys" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_bad_config_values_fail_before_any_build(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for text, field in (
        ("[detection]\ndetector = 'psychic'\n", "detector"),
        ("[study]\nfeatures = ['F_nope']\n", "F_nope"),
        ("[prognosis]\nparticles = 3\n", "config.prognosis.particles"),
        ("[testing]\nwindows = 100\nduration_s = 1.0\n", "config.testing.windows"),
        ("[evaluation]\nseed = 1\n", "config.evaluation.seed"),  # the development seed
        ("[evaluation]\nseed = -3\n", "config.evaluation.seed"),
        ("[evaluation]\nhealthy_histories = -1\n", "config.evaluation.healthy_histories"),
        ("[evaluation]\nhistories = 0\nhealthy_histories = 0\n", "config.evaluation.histories"),
        ("[evaluation]\nhealthy_max_fh = 5.0\n", "config.evaluation.healthy_max_fh"),
        ("[evaluation]\nseeds = 5\n", "config.evaluation.seeds"),
        ("[testing]\nusage = 'mission'\n", "config.testing.usage"),
        # a procedure of the sensor study: unknown point, bad suffix, twice, no ambient to trim at
        ("[sensor_study]\nprocedures = ['hover']\n", "config.sensor_study.procedures"),
        ("[sensor_study]\nprocedures = ['all+']\n", "config.sensor_study.procedures"),
        ("[sensor_study]\nprocedures = ['all', 'all']\n", "each procedure once"),
        (
            "[testing]\nusage = 'conditions'\n[sensor_study]\nprocedures = ['all+zero_trim']\n",
            "a conditions fleet flies no flights",
        ),
        (
            "[testing]\nclimate = false\n[sensor_study]\nprocedures = ['ground_run+zero_trim']\n",
            "climate is off",
        ),
    ):
        cfg = tmp_path / "c.toml"
        cfg.write_text(text)
        assert main(["study", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert field in err and "Traceback" not in err
        assert not (tmp_path / "o").exists()


def test_the_study_fleets_fly_missions(quick_study: Path) -> None:
    """The default fleets fly missions (issue 10): both fleets' records carry the flights'
    missions, phases and monitoring points (a ground run every step, in flight every
    ``in_flight_step_fh``), their oil leaves the conditions' 35-55 degC, the feature-selection
    database spans the monitor's oil window, and no failing unit outlives its history."""
    import pandas as pd

    m = json.loads((quick_study / "metrics.json").read_text())
    assert m["config"]["testing"]["usage"] == "missions"
    fs = json.loads((quick_study / "fs-db" / "manifest.json").read_text())
    assert fs["config"]["oil_temperature_c"] == [0.0, 90.0]
    t_fs = pd.read_parquet(quick_study / "fs-db" / "data", columns=["t_oil_c"])["t_oil_c"]
    assert t_fs.min() < 15.0 and t_fs.max() > 75.0
    for db in ("test-db", "eval-db"):
        manifest = json.loads((quick_study / db / "manifest.json").read_text())
        assert manifest["config"]["usage"] == "missions" and manifest["complete"]
        rec = pd.read_parquet(quick_study / db / "data")
        assert set(rec["monitoring_point"]) == {"ground_run", "in_flight"}
        assert rec["mission"].notna().all() and (rec["wear_volume_m3"] >= 0).all()
        assert rec["t_oil_c"].min() < 30.0 or rec["t_oil_c"].max() > 60.0
        lives = rec.groupby("history_id")["eol_fh"].first()
        assert lives[~rec.groupby("history_id")["healthy"].first()].notna().all()
    for feat in ("F_co", "F_AS"):
        assert m["features"][feat]["ra_mean"] is not None


@pytest.mark.slow  # a study of its own
def test_a_study_of_a_conditions_fleet(tmp_path: Path) -> None:
    """``[testing] usage = "conditions"`` gives the study before the missions: one flight
    condition per hour, no mission options in either fleet's config, the conditions' own oil
    temperatures in the feature-selection database; every stage still runs to a report
    (a small quick study: 3 + 1 histories a fleet)."""
    import pandas as pd

    cfg = tmp_path / "c.toml"
    cfg.write_text(
        "[testing]\nusage = 'conditions'\nhistories = 3\nhealthy_histories = 1\n"
        "[evaluation]\nhistories = 3\nhealthy_histories = 1\n[fault_study]\nenabled = false\n"
    )
    out = tmp_path / "o"
    argv = ["study", "--quick", "--config", str(cfg), "--out", str(out), "--quiet"]
    assert main([*argv, "--workers", "2"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert "oil_temperature_c" not in m["config"]["feature_selection"]
    for db in ("test-db", "eval-db"):
        manifest = json.loads((out / db / "manifest.json").read_text())
        assert manifest["config"]["usage"] == "conditions"
        assert not {"monitoring_points", "in_flight_step_fh"} & set(manifest["config"])
        rec = pd.read_parquet(out / db / "data")
        assert "monitoring_point" not in rec.columns
    assert (out / "report.html").is_file()
    for feat in ("F_co", "F_AS"):
        assert m["features"][feat]["ra_mean"] is not None


def test_quick_study_fault_stage(quick_study: Path) -> None:  # noqa: F811
    m = json.loads((quick_study / "metrics.json").read_text())
    faults = json.loads((quick_study / "faults.json").read_text())
    assert faults == json.loads((quick_study / "faults" / "faults.json").read_text())
    assert m["config"]["fault_study"] == {"enabled": True, "histories": 1, "filter_histories": 0}
    assert m["timings_s"]["fault_study"] >= 0.0
    stages = list(m["timings_s"])
    assert stages.index("temperature_envelope") < stages.index("fault_study")
    assert stages.index("fault_study") < stages.index("evaluation_database")
    fs = m["fault_study"]
    assert fs["faults"] == len(faults["faults"]) and "none" in faults["faults"]
    assert fs["histories_per_fault"] == 1 and fs["isolation_accuracy"] is None
    for per in faults["faults"].values():
        assert set(per) == {"F_co", "F_AS"}
        for block in per.values():
            lo, hi = block["false_alarm_rate_ci"]
            assert lo <= block["false_alarm_rate"] <= hi and block["n_histories"] == 1
    assert (quick_study / "figures" / "fault_false_alarms.png").stat().st_size > 1000
    assert not (quick_study / "figures" / "fault_confusion.png").exists()  # no diagnosis
    html = (quick_study / "report.html").read_text()
    assert 'id="faults"' in html and "Faults of the PCM's users, pump and sensors" in html


def test_bad_fault_study_config_fails_before_any_build(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for text, field in (
        ("[fault_study]\nhistories = 0\n", "config.fault_study.histories"),
        ("[fault_study]\nfilter_histories = -1\n", "config.fault_study.filter_histories"),
        ("[fault_study]\nenabled = 'yes'\n", "config.fault_study.enabled"),
        ("[fault_study]\nhistorys = 2\n", "config.fault_study.historys"),
    ):
        cfg = tmp_path / "c.toml"
        cfg.write_text(text)
        assert main(["study", "--config", str(cfg), "--faults", "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert field in err and "Traceback" not in err
        assert not (tmp_path / "o").exists()
