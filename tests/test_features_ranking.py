"""Ranking metrics against hand-computed cases, and the ranking on synthetic databases."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pcm_phm.cli import main
from pcm_phm.errors import InputError
from pcm_phm.features import FeatureModel, with_features
from pcm_phm.features.ranking import (
    METRICS,
    combined_score,
    monotonicity,
    prognosability,
    rank_features,
    separation_metrics,
    trajectory_metrics,
    trendability,
)
from pcm_phm.features.synthetic import synthetic_fs_records, synthetic_test_records, write_database


def test_monotonicity_hand_cases() -> None:
    assert monotonicity([np.arange(10.0)]) == 1.0
    assert monotonicity([-np.arange(10.0)]) == 1.0
    assert monotonicity([np.array([0.0, 1.0, 0.0, 1.0, 0.0])]) == 0.0
    # 3 rises, 1 fall over 4 steps -> 0.5
    assert monotonicity([np.array([0.0, 1.0, 2.0, 1.0, 3.0])]) == pytest.approx(0.5)


def test_trendability_and_prognosability_hand_cases() -> None:
    t = np.linspace(0, 1, 20)
    assert trendability([t, 2 * t + 1, t**1.0 * 5]) == pytest.approx(1.0)
    # a trajectory with the opposite trend still counts (absolute correlation)
    assert trendability([t, -t]) == pytest.approx(1.0)
    r = np.corrcoef(t, t**4)[0, 1]
    assert trendability([t, t**4, 3 * t]) == pytest.approx(abs(r))
    start, end = np.array([0.0, 0.0, 0.0]), np.array([1.0, 2.0, 3.0])
    assert prognosability(start, end) == pytest.approx(np.exp(-np.std(end) / 2.0))


def test_separation_metrics_hand_case() -> None:
    # two levels x two conditions; condition offset +-d at every level
    mean0, mean1, d, s = 0.0, 4.0, 0.5, 1.0
    rows = []
    rng = np.random.default_rng(3)
    for occ, m in ((0.0, mean0), (0.3, mean1)):
        for cond, off in (("hover", -d), ("cruise", d)):
            z = rng.standard_normal(200)
            z = (z - z.mean()) / z.std(ddof=1)  # exact within-group mean 0 and std 1
            rows.append(
                pd.DataFrame(
                    {
                        "occlusion": occ,
                        "degradation": occ / 0.3,
                        "condition": cond,
                        "x": m + off + s * z,
                    }
                )
            )
    df = pd.concat(rows, ignore_index=True)
    got = separation_metrics(df, "x", fisher_degradation=0.3)
    var = df.groupby("occlusion")["x"].var()
    assert got["fisher"] == pytest.approx((mean1 - mean0) ** 2 / var.sum())
    assert got["snr"] == pytest.approx(abs(mean1 - mean0) / np.sqrt(var.mean()))
    spread = np.std([-d, d], ddof=1)
    assert got["robustness"] == pytest.approx(np.exp(-spread / (mean1 - mean0)))
    assert 0.8 < got["spearman_occlusion"] <= 1.0


@pytest.fixture(scope="module")
def tables() -> tuple[pd.DataFrame, pd.DataFrame]:
    fs = synthetic_fs_records(21, levels=11, per_level=40)
    test = synthetic_test_records(22, histories=8, healthy_histories=4)
    model = FeatureModel.fit(fs)
    return with_features(fs, model), with_features(test, model)


def test_trajectory_metrics_on_synthetic_histories(tables) -> None:
    _, test = tables
    m = trajectory_metrics(test, "F_co")
    assert 0.5 < m["monotonicity"] <= 1.0
    assert 0.9 < m["trendability"] <= 1.0
    assert 0.8 < m["prognosability"] <= 1.0
    raw = trajectory_metrics(test, "dp_raw")
    assert raw["monotonicity"] < m["monotonicity"]  # raw dP follows the flow, not the clogging


def test_rank_features_orders_physics_features_first(tables) -> None:
    fs, test = tables
    table = rank_features(fs, test)
    assert list(table.columns[: len(METRICS) + 2]) == ["feature", *METRICS, "score"]
    ranked = table[~table["uses_truth"]]
    assert (np.diff(ranked["score"].to_numpy()) <= 0).all()
    assert ranked["rank"].tolist() == list(range(1, len(ranked) + 1))
    refs = table[table["uses_truth"]]  # simulation truth: listed after, not ranked
    assert "F_true_flow" in set(refs["feature"]) and refs["rank"].isna().all()
    assert refs.index.min() > ranked.index.max()
    order = list(table["feature"])
    assert order.index("F_co") < order.index("dp_raw")
    assert order.index("F_co") < order.index("dp_over_q")
    row = table.set_index("feature").loc["F_co"]
    assert row["score"] == pytest.approx(combined_score(row.to_dict()))
    assert row["fisher"] > table.set_index("feature").loc["dp_raw", "fisher"]
    with pytest.raises(InputError):
        rank_features(fs, test, features=["nope"])


def test_cli_features_rank(tmp_path, capsys) -> None:
    fs_dir, test_dir = tmp_path / "fs", tmp_path / "test"
    write_database(fs_dir, synthetic_fs_records(5, levels=6, per_level=20), "feature-selection")
    write_database(
        test_dir,
        synthetic_test_records(6, histories=3, healthy_histories=2, step_fh=25.0),
        "testing",
    )
    out = tmp_path / "rank.json"
    model = tmp_path / "model.json"
    code = main(
        [
            "features",
            "rank",
            "--fs-db",
            str(fs_dir),
            "--test-db",
            str(test_dir),
            "--json",
            str(out),
            "--model-out",
            str(model),
        ]
    )
    assert code == 0
    assert "F_co" in capsys.readouterr().out
    rows = json.loads(out.read_text())
    assert {r["feature"] for r in rows} >= {"F_co", "F_AS", "dp_raw"}
    for r in rows:
        assert set(METRICS) | {"feature", "score"} <= set(r)
    assert FeatureModel.from_json(model).k["F_co"] > 0
    assert (
        main(["features", "rank", "--fs-db", str(tmp_path / "none"), "--test-db", str(test_dir)])
        == 2
    )


def test_snr_and_robustness_are_in_occlusion_units() -> None:
    # level means m = g phi, within-level std s, condition offsets +-d: in occlusion units the
    # scatter is s/g and d/g, whatever the gain g (a rescaled feature ranks the same)
    phi = np.linspace(0.0, 1.0, 11)
    s, d = 0.05, 0.02
    rng = np.random.default_rng(4)
    rows = []
    for p_l in phi:
        for cond, off in (("hover", -d), ("cruise", d)):
            z = rng.standard_normal(100)
            z = (z - z.mean()) / z.std(ddof=1)
            rows.append(
                pd.DataFrame(
                    {"occlusion": p_l, "degradation": p_l, "condition": cond, "z": z, "off": off}
                )
            )
    df = pd.concat(rows, ignore_index=True)
    got = {}
    for gain in (1.0, 1e-10):
        df["x"] = gain * (df["occlusion"] + df["off"] + s * df["z"])
        # the same std at every level (exactly standardised z); in occlusion units: / gain
        within = float(df.groupby("occlusion")["x"].std(ddof=1).iloc[0]) / gain
        got[gain] = separation_metrics(df, "x")
        assert got[gain]["snr"] == pytest.approx(1.0 / within, rel=1e-6)
        assert got[gain]["robustness"] == pytest.approx(np.exp(-np.std([-d, d], ddof=1)), rel=1e-6)
    assert got[1.0]["fisher"] == pytest.approx(got[1e-10]["fisher"], rel=1e-9)
