"""The registries (issue 24) and the chain's settings declared once: every front end reads the
same declaration (PipelineConfig's fields; the registries' names) and checks a name the same way."""

from __future__ import annotations

import argparse
import inspect
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

import pcm_phm
from pcm_phm.cli import build_parser, main
from pcm_phm.detection import DETECTORS, Baseline, DetectorSpec, register_detector
from pcm_phm.detection.streaming import StreamingDetector, detector_memory
from pcm_phm.errors import InputError
from pcm_phm.pcm.models import MODELS, OcclusionFactory, get_model
from pcm_phm.physics import faults
from pcm_phm.physics.params import default_params
from pcm_phm.physics.sensor_registry import SENSORS, get_sensor, sensors_of_columns
from pcm_phm.pipeline import PipelineConfig
from pcm_phm.pipeline.config import settings, study_keys
from pcm_phm.records import AssessConfig
from pcm_phm.registry import Registry, load_plugins
from pcm_phm.simulation import SENSOR_COLUMNS
from pcm_phm.study import DEFAULT_CONFIG, load_config


def test_a_registry_names_the_parameter_and_a_near_miss() -> None:
    reg: Registry[int] = Registry("colour", "colours")
    reg.register("red", 1)
    assert reg.resolve("red") == 1 and "red" in reg and ["x"] not in reg  # type: ignore[comparison-overlap]
    with pytest.raises(InputError, match=r"colour='rde' is not valid: one of \['red'\]"):
        reg.resolve("rde")
    with pytest.raises(InputError, match=r"^paint=\['red'\]"):  # unhashable: still a user error
        reg.resolve(["red"], field="paint")
    with pytest.raises(InputError, match="did you mean 'cusum'"):
        pcm_phm.detect("fs", "test", "F_co", "cusm")
    with pytest.raises(InputError, match="plugins='no_such_plugin_module'"):
        load_plugins(["no_such_plugin_module"], environment=False, entry_points=False)


def test_the_detector_spec_says_what_streaming_and_the_monitor_need() -> None:
    assert detector_memory("ninety_ninety", {"window": 4}) == 3
    assert detector_memory("cusum", {}) is None
    cfg = AssessConfig(detector="ks", window=7, persistence=2)
    assert cfg.detector_options() == {"persistence": 2, "reference_records": 0, "window": 7}
    nn = AssessConfig(quantile=0.8, fraction=0.7).detector_options()
    assert nn["baseline_quantile"] == 0.8 and nn["fraction"] == 0.7 and nn["window"] == 10

    def last_two(x, baseline, options):  # type: ignore[no-untyped-def]
        z = np.asarray(x, dtype=float)
        s = z + np.r_[0.0, z[:-1]]
        return np.clip(s / options["limit"], 0, 1), s >= options["limit"]

    spec = DetectorSpec(
        "wrong_name", last_two, {"limit": 3.0, "span": 2}, memory=lambda o: 1,
        monitor_options={"span": "window"}, threshold=lambda b, o: float(o["limit"]),
    )  # fmt: skip
    try:
        assert register_detector("last_two", spec).name == "last_two"
        b = Baseline.from_samples("x", np.arange(10.0))
        stream = StreamingDetector(b, "last_two", reference_records=0)
        assert stream.memory == 1
        x = np.array([0.0, 1.0, 2.5, 0.1, 3.0, 0.5])
        online = np.concatenate([stream.update(x[k : k + 1])[1] for k in range(x.size)])
        assert online.tolist() == last_two(x, b, {"limit": 3.0})[1].tolist()
        assert AssessConfig(detector="last_two", window=5).detector_options()["span"] == 5
    finally:
        DETECTORS.pop("last_two")


def test_the_sensor_registry_agrees_with_the_simulator_and_the_faults() -> None:
    params = default_params()
    for s in SENSORS.values():
        assert set(s.columns) <= set(SENSOR_COLUMNS), s.name
        assert s.specification(params) is not None
        for place, column in zip(s.places or (s.name,), s.columns, strict=True):
            assert faults.SENSOR_COLUMNS.get(place, column) == column, place
    places = {p for s in SENSORS.values() for p in s.places or (s.name,)}
    assert set(faults.SENSOR_PLACES) <= places  # every fault place is a registered sensor's
    assert sensors_of_columns(("t_oil_c", "q_orifice_m3s")) == ("dp_orifice", "oil_temperature")
    assert sensors_of_columns(("true_q_hp_filter_m3s",)) is None
    with pytest.raises(InputError, match="did you mean 'lvdt'"):
        get_sensor("lvd")


def test_the_default_model_is_the_occlusion_factory() -> None:
    assert isinstance(get_model("occlusion"), OcclusionFactory) and list(MODELS) == ["occlusion"]
    with pytest.raises(InputError, match=r"config\.prognosis\.model='occlusin'.*did you mean"):
        get_model("occlusin", field="config.prognosis.model")


def test_prognose_takes_the_flagged_settings_with_their_defaults() -> None:
    """``pcm_phm.prognose``'s chain parameters are PipelineConfig's flagged fields, with the
    same defaults and documentation; the CLI's flags too."""
    flagged = {f.name: f for f in settings(flagged=True)}
    params = inspect.signature(pcm_phm.prognose).parameters
    assert list(flagged) == [n for n in params if n in {f.name for f in fields(PipelineConfig)}]
    for name, f in flagged.items():
        assert params[name].default == f.default, name
        assert f"{name} : {f.type}, default {f.default!r}" in (pcm_phm.prognose.__doc__ or "")
    parser = next(
        p
        for a in build_parser()._actions
        if isinstance(a, argparse._SubParsersAction)
        for n, p in a.choices.items()
        if n == "prognose"
    )
    actions = {a.option_strings[0]: a for a in parser._actions if a.option_strings}
    for name, f in flagged.items():
        action = actions[f.metadata["flag"]]
        if not f.metadata["flag"].startswith("--no-"):
            assert action.default == f.default, name
    assert "--model" in actions and "--detector" in actions
    assert "{settings}" not in (PipelineConfig.__doc__ or "")


def test_the_study_reads_the_chain_settings_from_the_same_fields(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert PipelineConfig.from_study(DEFAULT_CONFIG) == PipelineConfig()
    keys = study_keys()
    assert keys["model"] == ("prognosis", "model") and keys["detector"] == ("detection", "detector")
    for section, key in keys.values():  # each key a study configuration accepts
        assert key in load_config(None)[section] or section == "prognosis"
    for text, field in (
        ("[prognosis]\nmodel = 'occlusin'\n", "config.prognosis.model='occlusin'"),
        ("[prognosis]\nmethod = 'orchad'\n", "did you mean 'orchard'"),
        ("[study]\nplugins = ['no_such_plugin_module']\n", "config.study.plugins"),
        ("[study]\nplugins = 'x'\n", "config.study.plugins"),
    ):
        cfg = tmp_path / "c.toml"
        cfg.write_text(text)
        assert main(["study", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert field in err and "Traceback" not in err, err
        assert not (tmp_path / "o").exists()
