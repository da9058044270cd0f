"""run_detection on synthetic databases, its JSON, the figure and the CLI."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pcm_phm.cli import main
from pcm_phm.detection import run_detection
from pcm_phm.errors import InputError
from pcm_phm.features import FeatureModel, with_features
from pcm_phm.features.synthetic import synthetic_fs_records, synthetic_test_records, write_database


@pytest.fixture(scope="module")
def tables() -> tuple[pd.DataFrame, pd.DataFrame]:
    fs = synthetic_fs_records(31, levels=11, per_level=60)
    test = synthetic_test_records(32, histories=10, healthy_histories=20)
    model = FeatureModel.fit(fs)
    return with_features(fs, model), with_features(test, model)


def test_per_history_table_and_summary(tables) -> None:
    fs, test = tables
    res = run_detection(fs, test, "F_co")
    ph = res.per_history
    assert list(ph.columns[:5]) == [
        "history_id",
        "healthy",
        "detection_time_fh",
        "degradation_at_detection",
        "alarmed",
    ]
    assert len(ph) == test["history_id"].nunique()
    # NaN detection time exactly when no alarm
    assert (ph["detection_time_fh"].isna() == ~ph["alarmed"]).all()
    faulty = ph[~ph["healthy"]]
    assert faulty["alarmed"].all()
    # detection before the critical occlusion, early in the life (paper: < 40 %)
    assert 0.0 < res.detection_degradation_median < 0.4
    assert res.detection_degradation_median == pytest.approx(
        np.median(faulty["degradation_at_detection"])
    )
    assert res.false_alarm_rate == pytest.approx(ph[ph["healthy"]]["alarmed"].mean())
    assert res.false_alarm_rate <= 0.05
    # the trace's first alarm is the reported detection
    hid = int(faulty["history_id"].iloc[0])
    tr = res.traces[hid]
    first = tr.loc[tr["alarm"], "time_fh"].iloc[0]
    assert first == faulty["detection_time_fh"].iloc[0]
    assert tr["confidence"].between(0, 1).all()


def test_detection_is_later_with_a_longer_window(tables) -> None:
    fs, test = tables
    short = run_detection(fs, test, "F_co", window=5, persistence=1)
    long = run_detection(fs, test, "F_co", window=40, persistence=1)
    f = ~short.per_history["healthy"]
    assert (
        long.per_history.loc[f, "detection_time_fh"].to_numpy()
        >= short.per_history.loc[f, "detection_time_fh"].to_numpy()
    ).all()


@pytest.mark.parametrize("detector", ["cusum", "ks"])
def test_alternative_detectors_detect(tables, detector: str) -> None:
    fs, test = tables
    res = run_detection(fs, test, "F_AS", detector)
    assert res.detector == detector
    assert res.detection_rate == 1.0
    assert res.detection_degradation_median < 0.5


def test_json_is_strict_and_complete(tables) -> None:
    fs, test = tables
    res = run_detection(fs, test, "F_co")
    doc = res.to_json()
    text = json.dumps(doc, allow_nan=False)
    back = json.loads(text)
    assert back["false_alarm_rate"] == res.false_alarm_rate
    assert len(back["histories"]) == len(res.per_history)
    healthy = [h for h in back["histories"] if h["healthy"] and not h["alarmed"]]
    assert healthy and healthy[0]["detection_time_fh"] is None


def test_bad_inputs(tables) -> None:
    fs, test = tables
    with pytest.raises(InputError, match="detector"):
        run_detection(fs, test, "F_co", "nope")
    with pytest.raises(InputError, match="feature"):
        run_detection(fs, test, "F_nope")
    with pytest.raises(InputError, match="option"):
        run_detection(fs, test, "F_co", alpha=0.1)


def test_plot_writes_png(tables, tmp_path) -> None:
    fs, test = tables
    res = run_detection(fs, test, "F_co")
    path = tmp_path / "fig3.png"
    res.plot(str(path))
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob("*.tmp*"))


def test_cli_detect(tmp_path, capsys) -> None:
    fs_dir, test_dir = tmp_path / "fs", tmp_path / "test"
    write_database(fs_dir, synthetic_fs_records(41, levels=6, per_level=30), "feature-selection")
    write_database(
        test_dir,
        synthetic_test_records(42, histories=3, healthy_histories=3, step_fh=20.0),
        "testing",
    )
    out, png = tmp_path / "det.json", tmp_path / "det.png"
    args = ["detect", "--fs-db", str(fs_dir), "--test-db", str(test_dir), "--feature", "F_co"]
    assert main([*args, "--window", "8", "--json", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "false_alarm_rate" in text and "detection_degradation_median" in text
    doc = json.loads(out.read_text())
    assert {"false_alarm_rate", "detection_degradation_median", "histories"} <= set(doc)
    assert doc["options"]["window"] == 8
    assert len(doc["histories"]) == 6 and png.exists()
    assert main([*args[:-1], "F_nope"]) == 2
    assert main([*args, "--detector", "sprt"]) == 2
    missing = [
        "detect",
        "--fs-db",
        str(tmp_path / "x"),
        "--test-db",
        str(test_dir),
        "--feature",
        "F_co",
    ]
    assert main(missing) == 2
    assert "--fs-db=" in capsys.readouterr().err  # the flag as typed
