"""Plug-ins (issue 24): a detector, a feature and a degradation model defined outside the package
(tests/plugins/pcm_phm_toys.py) join the registries and run through the pipeline, the API, the
command line (in this process and in a fresh one) and the study, with no edit inside src/.

The toys' outputs are known in advance, so the tests see that they really ran: ``toy_kth``
alarms at a history's ``AT + persistence - 1``-th record whatever the values, and
``toy_countdown`` predicts every unit's end of life ``LIFE_FH`` after its first measurement (to
within the prediction step).
"""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
import pandas as pd
import pytest

import pcm_phm
from pcm_phm import registry
from pcm_phm.cli import main
from pcm_phm.detection import DETECTORS
from pcm_phm.detection.detectors import COMMON_DEFAULTS
from pcm_phm.errors import InputError
from pcm_phm.features import FEATURES, feature_sensors
from pcm_phm.features.synthetic import synthetic_fs_records, synthetic_test_records, write_database
from pcm_phm.pcm import MODELS
from pcm_phm.pcm.diagnosis import CONFUSERS, FEATURE_SENSORS
from pcm_phm.pipeline import Pipeline, PipelineConfig

PLUGINS = Path(__file__).resolve().parent / "plugins"
ROOT = Path(__file__).resolve().parents[1]
MODULE = "pcm_phm_toys"
HAZARD = (0.95, 1.05)
PERSISTENCE = int(COMMON_DEFAULTS["persistence"])
STEP_FH = 25.0  # the prediction step of pcm_phm.pcm.prognose_database (its default)


def _unregister() -> None:
    for reg, name in ((DETECTORS, "toy_kth"), (FEATURES, "toy_dp"), (MODELS, "toy_countdown")):
        reg.pop(name, None)
    sys.modules.pop(MODULE, None)
    registry._LOADED.pop(MODULE, None)


@pytest.fixture(scope="module")
def toys() -> Iterator[ModuleType]:
    """The toy plug-in, imported (so registered) for this module's tests and removed after them:
    the registries of the other tests' process stay the package's own."""
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(PLUGINS))
        _unregister()
        module = importlib.import_module(MODULE)
        try:
            yield module
        finally:
            _unregister()


@pytest.fixture(scope="module")
def tables() -> tuple[pd.DataFrame, pd.DataFrame]:
    """Small synthetic databases (raw records, no feature column)."""
    fs = synthetic_fs_records(1, levels=11, per_level=20)
    test = synthetic_test_records(2, histories=2, healthy_histories=1, step_fh=25.0)
    return fs, test


@pytest.fixture(scope="module")
def dbs(tables: tuple[pd.DataFrame, pd.DataFrame], tmp_path_factory) -> tuple[Path, Path]:  # type: ignore[no-untyped-def]
    root = tmp_path_factory.mktemp("plugin-dbs")
    write_database(root / "fs", tables[0], "feature-selection", seed=1)
    write_database(root / "test", tables[1], "testing", seed=2)
    return root / "fs", root / "test"


def expected_alarm_times(records: pd.DataFrame, at: int) -> dict[int, float]:
    """history -> the time of its ``at + persistence - 1``-th record (time order)."""
    out = {}
    for hid, g in records.groupby("history_id"):
        t = np.sort(g["time_fh"].to_numpy(float), kind="stable")
        out[int(hid)] = float(t[at + PERSISTENCE - 1])
    return out


def check_countdown(predictions: pd.DataFrame, records: pd.DataFrame, life_fh: float) -> None:
    """Every prediction is the toy's: RUL = life - (t - the history's first time), to within
    the prediction step."""
    assert len(predictions)
    t0 = records.groupby("history_id")["time_fh"].min()
    expected = life_fh - (predictions["time_fh"] - predictions["history_id"].map(t0))
    gap = expected.to_numpy(float) - predictions["rul_median_fh"].to_numpy(float)
    assert np.all(np.abs(gap) <= STEP_FH), gap


def test_the_toys_join_the_registries(toys: ModuleType) -> None:
    assert {"toy_kth", "ninety_ninety"} <= set(DETECTORS) and "toy_countdown" in MODELS
    assert FEATURES["toy_dp"].unit == "bar"
    # the feature's sensors come from its columns through the sensor registry
    assert feature_sensors("toy_dp") == ("dp_hp_filter",)
    assert FEATURE_SENSORS["toy_dp"] == ("dp_hp_filter",)
    assert CONFUSERS["toy_dp"] == frozenset({"sensor:dp_hp_filter"})
    with pytest.raises(InputError, match="did you mean 'toy_kth'"):
        PipelineConfig(detector="toy_kht")
    with pytest.raises(InputError, match="model='toy_countdwn'.*did you mean 'toy_countdown'"):
        Pipeline(PipelineConfig(model="toy_countdwn"), "F_co", HAZARD).fit(
            synthetic_fs_records(0, levels=3, per_level=4)
        )


def test_the_pipeline_runs_the_toy_detector_and_model(
    toys: ModuleType, tables: tuple[pd.DataFrame, pd.DataFrame]
) -> None:
    fs, test = tables
    config = PipelineConfig(detector="toy_kth", model="toy_countdown", particles=50)
    pipe = Pipeline(config, "F_co", HAZARD).fit(fs)  # raw records: the feature model too
    assert pipe is pipe.fit(fs) and pipe.feature_model is not None
    steps = pipe.steps
    assert steps["detection"].detector.fn is toys.kth_record
    assert steps["prognosis"].factory is MODELS["toy_countdown"]
    res = pipe.run(test)  # raw records: the feature computed by the fitted feature model
    per = res.detection.per_history.set_index("history_id")["detection_time_fh"]
    assert per.to_dict() == expected_alarm_times(test, toys.AT)
    assert res.detection.detector == "toy_kth" and res.detection.false_alarm_rate == 1.0
    check_countdown(res.prognosis.predictions, test, toys.LIFE_FH)
    assert res.prognosis.tracks["growth_est_per_fh"].isna().all()  # the toy reports no rate
    assert np.allclose(
        res.prognosis.tracks["degradation_est"],
        1.0
        - (toys.LIFE_FH - (res.prognosis.tracks["time_fh"] - test["time_fh"].min())) / toys.LIFE_FH,
    )


def test_the_api_and_the_command_line_take_the_toy_names(
    toys: ModuleType,
    dbs: tuple[Path, Path],
    tables: tuple[pd.DataFrame, pd.DataFrame],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    fs, test = dbs
    det = pcm_phm.detect(fs, test, "toy_dp", "toy_kth")  # the toy feature and the toy detector
    got = det.per_history.set_index("history_id")["detection_time_fh"].to_dict()
    assert got == expected_alarm_times(tables[1], toys.AT)
    res = pcm_phm.prognose(
        fs, test, "F_co", particles=50, detector="toy_kth", model="toy_countdown"
    )
    check_countdown(res.predictions, tables[1], toys.LIFE_FH)
    out = tmp_path / "prog"
    argv = ["prognose", "--fs-db", str(fs), "--test-db", str(test), "--feature", "F_co"]
    argv += ["--particles", "50", "--detector", "toy_kth", "--quiet", "--no-figures"]
    assert main([*argv, "--out", str(out), "--model", "toy_countdown"]) == 0
    check_countdown(pd.read_parquet(out / "predictions.parquet"), tables[1], toys.LIFE_FH)
    capsys.readouterr()
    assert main([*argv, "--out", str(tmp_path / "p2"), "--model", "toy_countdwn"]) == 2
    err = capsys.readouterr().err
    assert "--model='toy_countdwn'" in err and "did you mean 'toy_countdown'?" in err
    assert not (tmp_path / "p2").exists()


def test_a_fresh_process_loads_the_plugin_by_name(
    dbs: tuple[Path, Path], tables: tuple[pd.DataFrame, pd.DataFrame]
) -> None:
    """``pcm-phm`` in a new process: the plug-in named by the environment, or by ``--plugin``."""
    fs, test = dbs
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), str(PLUGINS)])}
    argv = [sys.executable, "-m", "pcm_phm.cli"]
    cmd = ["detect", "--fs-db", str(fs), "--test-db", str(test), "--feature", "toy_dp"]
    cmd += ["--detector", "toy_kth", "--json", "-"]
    done = subprocess.run(
        [*argv, *cmd], env={**env, registry.PLUGINS_ENV: MODULE}, capture_output=True,
        text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    payload = json.loads(done.stdout)
    times = {h["history_id"]: h["detection_time_fh"] for h in payload["histories"]}
    assert payload["detector"] == "toy_kth" and times == expected_alarm_times(tables[1], 3)
    help_text = subprocess.run(
        [*argv, "--plugin", MODULE, "prognose", "--help"], env=env, capture_output=True,
        text=True, timeout=600, check=True,
    ).stdout  # fmt: skip
    assert "toy_kth" in help_text  # the registered detectors are listed
    bad = subprocess.run(
        [*argv, *cmd], env=env, capture_output=True, text=True, timeout=600, check=False
    )  # without the plug-in: an unknown detector, refused by the registry
    assert bad.returncode == 2 and "--detector='toy_kth' is not valid" in bad.stderr


def test_the_study_runs_the_plugins_its_configuration_names(
    toys: ModuleType, tmp_path: Path
) -> None:
    """A small study (quick sizes, 2 + 1 histories a fleet, no PHME20, no fault stage) with
    ``[study] plugins``, ``[detection] detector`` and ``[prognosis] model`` naming the toys."""
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        f"[study]\nplugins = ['{MODULE}']\nphme20_data = '{tmp_path / 'no-phme20'}'\n"
        "[detection]\ndetector = 'toy_kth'\n[prognosis]\nmodel = 'toy_countdown'\n"
        "[testing]\nusage = 'conditions'\nhistories = 2\nhealthy_histories = 1\n"
        "[evaluation]\nhistories = 2\nhealthy_histories = 1\n[fault_study]\nenabled = false\n"
        "[sensor_study]\naccuracies_fs = [0.001]\nparticles = 50\n"
        "[maintenance]\nhelicopters = 4\nyears = 2.0\n"
    )
    out = tmp_path / "o"
    argv = ["study", "--quick", "--config", str(cfg), "--out", str(out), "--quiet"]
    assert main([*argv, "--workers", "2"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["config"]["detection"]["detector"] == "toy_kth"
    assert m["config"]["prognosis"]["model"] == "toy_countdown"
    assert "toy_dp" in {r["feature"] for r in json.loads((out / "ranking.json").read_text())}
    records = pd.read_parquet(out / "eval-db" / "data")
    for feat in ("F_co", "F_AS"):
        det = json.loads((out / f"detection_{feat}.json").read_text())
        assert det["detector"] == "toy_kth" and det["false_alarm_rate"] == 1.0
        times = {h["history_id"]: h["detection_time_fh"] for h in det["histories"]}
        assert times == expected_alarm_times(records, toys.AT)
        table = pd.read_parquet(out / f"prognosis_{feat}" / "baselines.parquet")
        physics = table[table["baseline"] == "particle_filter"]  # the filter's own predictions
        check_countdown(physics, records, toys.LIFE_FH)
    assert (out / "report.html").is_file()
