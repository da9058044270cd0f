"""Recordings as they come: the Monitor reads through what rigs and aircraft do to a signal.

Corrupted copies of PHME20 *training* runs (the validation runs are never read here), made by the
test itself: heavy white noise, spikes, zero dropouts, stuck segments, a slow bias, pump-off
stretches and a sampling-rate change. Each corruption alone keeps the λ-point headline within
0.05 of the clean copy's (scored against the clean run's end of life); every pair of them runs
without an error and without a NaN where the Monitor issues a value.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest

from pcm_phm.records.assess import AssessConfig, assess_run, learn_prior
from pcm_phm.records.phme20 import find_data_dir, score_run
from pcm_phm.records.readers import PSI_TO_PA, RecordedRun, load_phme20

try:
    DATA = find_data_dir()
except Exception:  # pragma: no cover - data not on this machine
    DATA = None

pytestmark = pytest.mark.skipif(DATA is None, reason="PHME20 data folder not found")

TRAIN = (1, 2, 5, 6, 9, 10, 33, 34, 37, 38, 41, 42)
ASSESSED = (3, 7, 35)
CFG = AssessConfig(n_particles=1000, predict_every=2.0)
Corruption = Callable[[RecordedRun, np.random.Generator], RecordedRun]


def _noise(run: RecordedRun, rng: np.random.Generator) -> RecordedRun:
    """Heavy white noise: 1 psi per sample on top of the rig's ≈ 0.6 psi."""
    return replace(run, dp_pa=run.dp_pa + rng.normal(0.0, 1.0 * PSI_TO_PA, run.dp_pa.size))


def _spikes(run: RecordedRun, rng: np.random.Generator) -> RecordedRun:
    """1 % of the samples off by 5-20 psi either way."""
    dp = run.dp_pa.copy()
    i = rng.choice(dp.size, size=dp.size // 100, replace=False)
    dp[i] += rng.choice([-1.0, 1.0], i.size) * rng.uniform(5.0, 20.0, i.size) * PSI_TO_PA
    return replace(run, dp_pa=dp)


def _dropouts(run: RecordedRun, rng: np.random.Generator) -> RecordedRun:
    """Bursts of 1-5 readings of exactly 0 (≈ 3 % of the samples)."""
    dp = run.dp_pa.copy()
    for start in rng.choice(dp.size - 5, size=dp.size // 100, replace=False):
        dp[start : start + int(rng.integers(1, 6))] = 0.0
    return replace(run, dp_pa=dp)


def _stuck(run: RecordedRun, rng: np.random.Generator) -> RecordedRun:
    """Three 3-s stretches where the reading freezes at its value."""
    dp = run.dp_pa.copy()
    n = int(round(3.0 / float(np.median(np.diff(run.time)))))
    for start in rng.choice(np.arange(50, dp.size - n), size=3, replace=False):
        dp[start : start + n] = dp[start]
    return replace(run, dp_pa=dp)


def _bias(run: RecordedRun, rng: np.random.Generator) -> RecordedRun:
    """A slow drift of the transducer's zero, 0 to +0.1 psi over the record (a 0-30 psid
    transducer's 0.3 % FS: its datasheet zero drift; the clean record starts near 1 psi)."""
    ramp = np.linspace(0.0, 0.1 * PSI_TO_PA, run.dp_pa.size)
    return replace(run, dp_pa=run.dp_pa + ramp)


def _pump_off(run: RecordedRun, rng: np.random.Generator) -> RecordedRun:
    """The pump stops for 4 s every 60 s: no flow, the pressure drop falls to 5 %."""
    off = (run.time - run.time[0]) % 60.0 >= 56.0
    assert run.flow is not None
    flow = np.where(off, 0.0, run.flow)
    return replace(run, dp_pa=np.where(off, 0.05 * run.dp_pa, run.dp_pa), flow=flow)


def _rate_change(run: RecordedRun, rng: np.random.Generator) -> RecordedRun:
    """The logger drops from 10 Hz to 5 Hz after the first 40 % of the record."""
    keep = np.ones(run.time.size, dtype=bool)
    later = np.arange(run.time.size) >= int(0.4 * run.time.size)
    keep[later & (np.arange(run.time.size) % 2 == 1)] = False
    flow = run.flow[keep] if run.flow is not None else None
    return replace(run, time=run.time[keep], dp_pa=run.dp_pa[keep], flow=flow)


CORRUPTIONS: dict[str, Corruption] = {
    "white_noise": _noise,
    "spikes": _spikes,
    "dropouts": _dropouts,
    "stuck": _stuck,
    "bias": _bias,
    "pump_off": _pump_off,
    "rate_change": _rate_change,
}


@pytest.fixture(scope="module")
def setting() -> dict:
    data = load_phme20(DATA)
    train = [r for r in data.training if r.meta["sample"] in TRAIN]
    runs = [r for r in data.training if r.meta["sample"] in ASSESSED]
    prior = learn_prior(train, data.failure_dp_pa, CFG)
    horizon = CFG.horizon_factor * float(prior.lives.max())
    return {"prior": prior, "runs": runs, "fail": data.failure_dp_pa, "horizon": horizon}


def _score(setting: dict, clean: RecordedRun, seen: RecordedRun) -> float:
    res = assess_run(seen, setting["fail"], setting["prior"], CFG, keep_distributions=True)
    out = res.to_pandas()
    issued = out["rul_median"].notna()
    assert issued.any(), "no prediction"
    for col in ("rul_mean", "rul_median", "rul_p05", "rul_p95", "rul_censored"):
        assert np.isfinite(out.loc[issued, col]).all(), col
    assert np.isfinite(out["time"]).all()
    scored = score_run(clean, res, setting["fail"], setting["horizon"], setting["prior"])
    assert scored["detected"], "not detected before the end of life"
    return float(scored["method"]["ra_lambda"])


@pytest.fixture(scope="module")
def clean_scores(setting: dict) -> list[float]:
    return [_score(setting, r, r) for r in setting["runs"]]


@pytest.mark.parametrize("name", sorted(CORRUPTIONS))
def test_one_corruption_keeps_the_headline(name: str, setting: dict, clean_scores) -> None:
    rng = np.random.default_rng(sorted(CORRUPTIONS).index(name))
    seen = [_score(setting, r, CORRUPTIONS[name](r, rng)) for r in setting["runs"]]
    assert np.mean(seen) == pytest.approx(np.mean(clean_scores), abs=0.05), (seen, clean_scores)


@pytest.mark.parametrize("pair", list(itertools.combinations(sorted(CORRUPTIONS), 2)))
def test_two_corruptions_run_without_error_or_nan(pair: tuple[str, str], setting: dict) -> None:
    rng = np.random.default_rng(7)
    run = setting["runs"][0]
    seen = CORRUPTIONS[pair[1]](CORRUPTIONS[pair[0]](run, rng), rng)
    assert np.isfinite(_score(setting, run, seen))


def test_the_monitor_flags_what_it_leaves_out(setting: dict) -> None:
    from pcm_phm.records.monitor import Monitor

    rng = np.random.default_rng(3)
    run = _stuck(_dropouts(_spikes(setting["runs"][0], rng), rng), rng)
    mon = Monitor(setting["fail"], setting["prior"], CFG)
    mon.update(run.time, run.dp_pa, run.flow)
    flags = mon.flagged
    assert flags["dropouts"] > 50 and flags["stuck"] > 20 and flags["outliers"] > 10
    clean = Monitor(setting["fail"], setting["prior"], CFG)
    r0 = setting["runs"][0]
    clean.update(r0.time, r0.dp_pa, r0.flow)
    # the clean record: its own two readings of exactly 0 psid, nothing stuck
    assert clean.flagged["dropouts"] <= 5 and clean.flagged["stuck"] == 0
