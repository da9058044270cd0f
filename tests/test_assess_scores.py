"""``assess --score``: recordings whose end of life is in the file are scored at the λ points,
the method beside the baselines on the same prediction times (issue 22: one scoring for fleets,
PHME20 and any recording with a known end of life)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import pcm_phm
from pcm_phm.cli import main
from pcm_phm.records.assess import AssessConfig, assess_run, learn_prior
from pcm_phm.records.phme20 import score_run
from pcm_phm.records.readers import ColumnSpec, read_run

FAIL_PSI = 20.0


def _rising(seed: int, t_end: float = 300.0, life: float = 250.0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, t_end, 0.1)
    dp = np.exp(np.log(25.0) * t / life) * (1.0 + 0.02 * rng.standard_normal(t.size))
    return pd.DataFrame({"t": t, "dp": dp})


def _files(tmp_path: Path) -> tuple[list[Path], list[Path]]:
    train = []
    for s in range(4):
        path = tmp_path / f"train{s}.csv"
        _rising(10 + s, life=230.0 + 15 * s).to_csv(path, index=False)
        train.append(path)
    runs = []
    for s, (t_end, life) in enumerate(((300.0, 240.0), (150.0, 260.0))):  # the 2nd never fails
        path = tmp_path / f"run{s}.csv"
        _rising(20 + s, t_end=t_end, life=life).to_csv(path, index=False)
        runs.append(path)
    return train, runs


KW = {"time_col": "t", "dp_col": "dp", "dp_unit": "psi", "particles": 200, "predict_every": 5.0}


def test_scores_the_method_beside_the_baselines_with_the_same_function(tmp_path: Path) -> None:
    train, runs = _files(tmp_path)
    res = pcm_phm.assess(runs, FAIL_PSI, train=train, score=True, **KW)
    assert res.scores is not None
    assert res.scores["not_scored"] == ["run1"]  # its dP never reaches the failure dP
    summary = res.scores["summary"]
    assert summary["n_runs"] == 1 and summary["n_detected"] == 1
    names = set(summary["baselines"])
    assert {"particle_filter", "similarity", "population_mean", "exponential"} <= names
    for m in (summary["method"], *summary["baselines"].values()):
        assert {"ra_lambda", "ra_lambda_0.5", "ra_mean_0.9", "mae_s"} <= set(m)
    # the same figure as score_run on the same run, assessed the same way
    spec = ColumnSpec(time_col="t", dp_unit="psi", dp_col="dp")
    fail_pa = FAIL_PSI * 6894.757293168361
    config = AssessConfig(n_particles=200, predict_every=5.0)
    prior = learn_prior([read_run(p, spec) for p in train], fail_pa, config)
    run = read_run(runs[0], spec)
    one = assess_run(run, fail_pa, prior, config, keep_distributions=True)
    direct = score_run(run, one, fail_pa, config.horizon_factor * float(prior.lives.max()), prior)
    got = res.scores["runs"][0]
    assert got["method"]["ra_lambda"] == pytest.approx(direct["method"]["ra_lambda"], abs=0)
    assert got["baselines"]["similarity"]["ra_lambda"] == pytest.approx(
        direct["baselines"]["similarity"]["ra_lambda"], abs=0
    )
    assert pcm_phm.assess(runs, FAIL_PSI, train=train, **KW).scores is None  # only when asked


def test_cli_prints_the_side_by_side_and_writes_the_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    train, runs = _files(tmp_path)
    out, js = tmp_path / "o.csv", tmp_path / "scores.json"
    args = ["assess", *map(str, runs), "--time-col", "t", "--dp-col", "dp", "--dp-unit", "psi",
            "--failure-dp", "20", "--particles", "150", "--out", str(out), "--score", str(js),
            "--train", *map(str, train)]  # fmt: skip
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "not scored: run1" in text and "similarity" in text and "ra_lambda" in text
    data = json.loads(js.read_text())
    assert data["summary"]["method"]["ra_lambda"] is not None
    before = runs[0].read_bytes()
    bad = [*args[:-5], "--score", str(runs[0]), "--overwrite", "--train", *map(str, train)]
    assert main(bad) == 2  # never over a recording
    assert "--score" in capsys.readouterr().err and runs[0].read_bytes() == before
