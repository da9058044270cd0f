"""PHME20 real data: the particle filter beats the exponential baseline on a subset of runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pcm_phm.io import write_json_atomic
from pcm_phm.records.assess import AssessConfig
from pcm_phm.records.phme20 import find_data_dir, validate_phme20
from pcm_phm.records.readers import PSI_TO_PA, load_phme20, phme20_condition

try:
    DATA = find_data_dir()
except Exception:  # pragma: no cover - data not on this machine
    DATA = None

needs_data = pytest.mark.skipif(DATA is None, reason="PHME20 data folder not found")


@needs_data
def test_loader_reads_all_runs_and_end_of_life() -> None:
    data = load_phme20(DATA)
    assert len(data.training) == 24 and len(data.validation) == 8
    assert data.failure_dp_pa == pytest.approx(20.0 * PSI_TO_PA)
    eols = [r.first_crossing(data.failure_dp_pa) for r in data.training + data.validation]
    assert 170 < min(eols) and max(eols) < 280  # README: between about 173 s and 278 s
    assert {r.meta["condition"] for r in data.validation} == {"small-0.475", "large-0.475"}
    assert phme20_condition(40) == ("large", 0.425)


@needs_data
def test_leave_one_condition_out_subset_beats_baseline(tmp_path: Path) -> None:
    """On training runs only (the validation runs are a held-out set no test asserts on)."""
    res = validate_phme20(
        DATA,
        config=AssessConfig(n_particles=300, predict_every=4.0),
        loco=True,
        validation=False,
        training_samples=(1, 2, 5, 6, 33, 34),
    )
    assert "validation" not in res and all(r["split"].startswith("loco") for r in res["runs"])
    v = res["loco"]
    assert v["n_detected"] == 6 == v["n_runs"] and v["undetected"] == []
    m, b = v["method"], v["baselines"]["exponential"]
    assert m["ra_lambda_0.5"] > 0.6
    assert m["ra_lambda_0.5"] > b["ra_lambda_0.5"] + 0.3
    assert m["mae_s"] < 0.5 * b["mae_s"]
    assert m["ra_lambda"] > v["baselines"]["population_mean"]["ra_lambda"]
    tables = {"method": m, **v["baselines"]}
    assert set(tables) == {"method", "particle_filter", "population_mean", "population_median",
                           "similarity", "exponential"}  # fmt: skip
    for who, s in tables.items():
        for key in ("ra_lambda", "ra_lambda_0.5"):
            lo, hi = s[f"{key}_ci"]
            assert lo <= s[key] <= hi, (who, key)
        # the headline is the mean of the three λ points, run by run
        per_run = [r["baselines"][who] if who != "method" else r["method"] for r in res["runs"]]
        assert s["ra_lambda"] == pytest.approx(np.mean([u["ra_lambda"] for u in per_run]))
        for u in per_run:
            three = [u[f"ra_lambda_{k}"] for k in ("0.25", "0.5", "0.75")]
            assert u["ra_lambda"] == pytest.approx(np.mean(three))
    assert np.isnan(v["baselines"]["population_mean"]["coverage_90"] or np.nan)
    assert 0.0 <= v["baselines"]["similarity"]["coverage_90"] <= 1.0
    for run in res["runs"]:
        tr = run["trace"]
        assert np.all(np.array(tr["rul_p05_s"]) <= np.array(tr["rul_median_s"]))
        assert len(tr["similarity_s"]) == len(tr["time_s"])
    out = tmp_path / "phme20.json"
    write_json_atomic(out, res)
    assert out.stat().st_size > 0 and not list(tmp_path.glob("*.tmp"))


@needs_data
def test_phme20_rows_do_not_depend_on_the_log_after_end_of_life() -> None:
    """The logs go on 25-80 s after clogging; a causal monitor gives the same rows without it."""
    from dataclasses import replace

    from pcm_phm.records.assess import assess_run, learn_prior

    data = load_phme20(DATA)
    train = [r for r in data.training if r.meta["sample"] in (1, 5, 33)]
    run = next(r for r in data.training if r.meta["sample"] == 9)
    cfg = AssessConfig(n_particles=200, predict_every=4.0)
    prior = learn_prior(train, data.failure_dp_pa, cfg)
    eol = run.first_crossing(data.failure_dp_pa)
    keep = run.time <= eol
    short = replace(run, time=run.time[keep], dp_pa=run.dp_pa[keep], flow=run.flow[keep])
    a = assess_run(run, data.failure_dp_pa, prior, cfg).to_pandas()
    b = assess_run(short, data.failure_dp_pa, prior, cfg).to_pandas()
    assert len(a) > len(b) > 10
    pd.testing.assert_frame_equal(a.iloc[: len(b)], b)
