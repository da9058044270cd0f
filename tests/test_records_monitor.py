"""The causal online monitor: chunked feeding equals the batch result, outputs up to t do not
depend on anything after t, and recordings as rigs and aircraft make them (irregular sampling,
gaps, 1 Hz to 1 kHz, a constant bias, runs cut before failure, training records that stop at
their threshold)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pcm_phm.detection.baseline import Baseline
from pcm_phm.detection.run import detect_history
from pcm_phm.detection.streaming import StreamingDetector
from pcm_phm.errors import InputError
from pcm_phm.records.assess import AssessConfig, Monitor, assess_run, learn_prior
from pcm_phm.records.blocks import BlockAverager, block_means
from pcm_phm.records.readers import RecordedRun

DP0_PA = 0.5e5
FAIL_PA = 5.0e5
EOL_S = 250.0
RATE = np.log(FAIL_PA / DP0_PA) / EOL_S
CFG = AssessConfig(n_particles=200, predict_every=5.0, baseline_span=30.0)


def _run(seed: int = 3, dt: float = 0.1, t_end: float = 300.0, noise: float = 0.02):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, t_end, dt)
    dp = DP0_PA * np.exp(RATE * t) * (1.0 + noise * rng.standard_normal(t.size))
    return t, dp


def _feed(mon: Monitor, t: np.ndarray, dp: np.ndarray, cuts: list[int]) -> pd.DataFrame:
    frames = []
    edges = [0, *sorted(set(cuts)), t.size]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        frames.append(mon.update(t[a:b], dp[a:b]))
    return pd.concat(frames, ignore_index=True)


@pytest.mark.parametrize("seed", range(5))
def test_chunks_of_any_size_give_the_batch_result(seed: int) -> None:
    t, dp = _run()
    rng = np.random.default_rng(seed)
    cuts = rng.integers(1, t.size, size=int(rng.integers(1, 9))).tolist()
    batch = Monitor(FAIL_PA, config=CFG).update(t, dp)
    mon = Monitor(FAIL_PA, config=CFG)
    chunked = _feed(mon, t, dp, cuts)
    pd.testing.assert_frame_equal(chunked, batch)
    pd.testing.assert_frame_equal(mon.rows, batch)
    assert batch["alarm"].any()


def test_sample_by_sample_equals_batch_with_a_trained_prior() -> None:
    train = [RecordedRun(f"r{s}", *_run(seed=s)) for s in (11, 12, 13)]
    prior = learn_prior(train, FAIL_PA, CFG)
    t, dp = _run(seed=5)
    t, dp = t[:1800], dp[:1800]
    batch = Monitor(FAIL_PA, prior, CFG).update(t, dp)
    mon = Monitor(FAIL_PA, prior, CFG)
    rows = pd.concat([mon.update(t[i : i + 1], dp[i : i + 1]) for i in range(t.size)])
    pd.testing.assert_frame_equal(rows.reset_index(drop=True), batch)


@pytest.mark.parametrize("t_cut", [60.0, 123.45, 200.0])
def test_truncating_or_replacing_the_future_leaves_the_past_unchanged(t_cut: float) -> None:
    t, dp = _run()
    full = Monitor(FAIL_PA, config=CFG)
    rows_full = full.update(t, dp)
    past = t <= t_cut
    cut = Monitor(FAIL_PA, config=CFG)
    cut.update(t[past], dp[past])
    rows_cut = pd.concat([cut.rows, cut.advance(t_cut)], ignore_index=True)
    keep = rows_full["time"] <= t_cut
    pd.testing.assert_frame_equal(rows_cut, rows_full[keep].reset_index(drop=True))
    # another future: the filter jams at once after t_cut
    other = np.where(past, dp, 3.0 * FAIL_PA)
    rows_other = Monitor(FAIL_PA, config=CFG).update(t, other)
    pd.testing.assert_frame_equal(
        rows_other[rows_other["time"] <= t_cut].reset_index(drop=True),
        rows_full[keep].reset_index(drop=True),
    )


def test_file_length_after_end_of_life_does_not_change_the_rows() -> None:
    """A PHME20-like log goes on 25-80 s after clogging; the rows before must not move."""
    t, dp = _run(t_end=330.0)
    short = Monitor(FAIL_PA, config=CFG).update(t[t < 260.0], dp[t < 260.0])
    long = Monitor(FAIL_PA, config=CFG).update(t, dp)
    pd.testing.assert_frame_equal(short, long.iloc[: len(short)])


def test_streaming_detector_is_the_batch_detector_in_chunks() -> None:
    rng = np.random.default_rng(0)
    base = Baseline.from_samples("x", rng.standard_normal(200))
    x = np.r_[rng.standard_normal(60), 3.0 + rng.standard_normal(60)]
    for name, opts in (
        ("ninety_ninety", {"window": 6, "persistence": 2}),
        ("cusum", {"k": 0.5, "h": 4.0, "persistence": 1}),
        ("ks", {"window": 8, "alpha": 1e-2}),
    ):
        conf_b, fault_b, alarm_b = detect_history(x, base, name, reference_records=0, **opts)
        det = StreamingDetector(base, name, reference_records=0, **opts)
        parts = [det.update(c) for c in np.split(x, [1, 2, 7, 30, 31, 90])]
        conf = np.concatenate([p[0] for p in parts])
        alarm = np.concatenate([p[2] for p in parts])
        np.testing.assert_allclose(conf, conf_b)
        np.testing.assert_array_equal(alarm, alarm_b)
        assert alarm_b.any() and not alarm_b[:60].all()


def test_block_averager_matches_batch_block_means_with_irregular_samples() -> None:
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.exponential(0.1, 2000))
    t = t[(t < 50.0) | (t > 80.0)]  # a 30-s gap
    z = rng.standard_normal(t.size)
    batch = block_means(t, z, 1.0)
    avg = BlockAverager(1.0, float(t[0]))
    parts = [avg.push(t[a:b], z[a:b]) for a, b in ((0, 7), (7, 500), (500, t.size))]
    parts.append(avg.advance(float(t[-1]) + 1.0))
    stamps = np.concatenate([p[0] for p in parts])
    means = np.concatenate([p[1] for p in parts])
    np.testing.assert_allclose(stamps, batch.time)
    np.testing.assert_allclose(means, batch.dp_pa)
    assert not np.any((stamps > 51.5 + t[0]) & (stamps < 80.0))  # no block inside the gap
    for s, m in zip(stamps, means, strict=True):  # each mean uses only samples before its stamp
        sel = (t >= s - 1.0 - 1e-9) & (t < s - 1e-9)
        assert m == pytest.approx(z[sel].mean())


@pytest.mark.parametrize("dt", [1.0, 0.1, 0.001])
def test_sampling_from_1_hz_to_1_khz_detects_and_converges(dt: float) -> None:
    t_end = 240.0 if dt >= 0.01 else 20.0
    rate = RATE if dt >= 0.01 else RATE * EOL_S / 25.0  # a fast rig at 1 kHz: EoL at 25 s
    eol = np.log(FAIL_PA / DP0_PA) / rate
    rng = np.random.default_rng(1)
    t = np.arange(0.0, t_end, dt)
    dp = DP0_PA * np.exp(rate * t) * (1.0 + 0.02 * rng.standard_normal(t.size))
    cfg = AssessConfig(n_particles=300, baseline_span=0.12 * eol, block_dt=eol / 250.0)
    res = assess_run(RecordedRun("r", t, dp), FAIL_PA, None, cfg)
    assert 0 < res.detection_time < 0.6 * eol
    late = res.alarm & (res.time > 0.6 * eol) & (res.time < 0.9 * eol)
    true = eol - res.time[late]
    assert late.sum() >= 5
    assert np.median(np.abs(res.rul_median[late] - true) / true) < 0.25


def test_constant_bias_and_cut_off_run_are_assessed() -> None:
    t, dp = _run()
    ref = assess_run(RecordedRun("r", t, dp), FAIL_PA, None, CFG)
    biased = assess_run(RecordedRun("r", t, dp + 0.02 * FAIL_PA), FAIL_PA, None, CFG)
    assert abs(biased.detection_time - ref.detection_time) <= 10.0
    cut = t < 0.7 * EOL_S  # stopped before failure: RUL unknown, still assessed
    res = assess_run(RecordedRun("r", t[cut], dp[cut]), FAIL_PA, None, CFG)
    assert res.alarm.any() and np.isfinite(res.rul_median[res.alarm]).all()
    assert np.all(res.rul_median[res.alarm] >= 0)


def test_training_run_that_stops_at_its_threshold_is_valid() -> None:
    """A rig that stops as soon as dP reaches the threshold: only the last raw sample touches
    it, no block mean does; end of life = that sample."""
    train = []
    for s in (21, 22, 23):
        t = np.arange(0.0, 300.0, 0.1)
        dp = DP0_PA * np.exp(RATE * (1.0 + 0.01 * (s - 20)) * t)  # EoL 247.5, 245.1, 242.7 s
        stop = int(np.argmax(dp >= FAIL_PA))
        train.append(RecordedRun(f"r{s}", t[: stop + 1], dp[: stop + 1]))
        assert block_means(train[-1].time, train[-1].dp_pa, 1.0).dp_pa.max() < FAIL_PA
    prior = learn_prior(train, FAIL_PA, CFG)
    np.testing.assert_allclose(prior.lives, [r.time[-1] - r.time[0] for r in train], atol=1e-9)
    never = RecordedRun("x", *_run(t_end=100.0))
    with pytest.raises(InputError, match="reaches --failure-dp"):
        learn_prior([never], FAIL_PA, CFG)


def test_bad_updates_are_clear_errors() -> None:
    mon = Monitor(FAIL_PA, config=CFG)
    mon.update([0.0, 0.1], [1.0, 2.0])
    with pytest.raises(InputError, match="time"):
        mon.update([0.05], [1.0])
    with pytest.raises(InputError, match="dp"):
        mon.update([1.0, 1.1], [1.0])
    with pytest.raises(InputError, match="dp"):
        mon.update([2.0], [np.nan])
    with pytest.raises(InputError, match="failure_dp"):
        Monitor(-1.0)
    with pytest.raises(InputError, match="baseline"):
        Monitor(FAIL_PA, config=AssessConfig(baseline="train"))


def test_cold_samples_are_locked_out_like_an_indicator_thermal_lockout() -> None:
    """A healthy (not clogging) filter through a cold spell: the viscous fluid raises the clean
    element's dP fivefold and the monitor alarms; with the oil-temperature window it skips those
    samples, counts them, and never alarms (no false "clogged" at −30 °C)."""
    from dataclasses import replace

    rng = np.random.default_rng(5)
    t = np.arange(0.0, 200.0, 0.1)
    dp = DP0_PA * (1.0 + 0.02 * rng.standard_normal(t.size))
    temp = np.full(t.size, 40.0)
    cold = (t > 80.0) & (t < 120.0)
    temp[cold] = -30.0
    dp[cold] *= 5.0
    open_ = Monitor(FAIL_PA, config=CFG)
    rows_open = open_.update(t, dp, temperature_c=temp)
    gated = Monitor(FAIL_PA, config=replace(CFG, oil_temperature_window_c=(0.0, 90.0)))
    rows_gated = gated.update(t, dp, temperature_c=temp)
    assert (
        rows_open["alarm"].any() and 80.0 < rows_open.loc[rows_open["alarm"], "time"].min() < 125.0
    )
    assert not rows_gated["alarm"].any()
    assert gated.locked_out == int(cold.sum()) and open_.locked_out == 0
    with pytest.raises(InputError, match="oil_temperature_window_c"):
        replace(CFG, oil_temperature_window_c=(10.0, 0.0))


def test_pooled_prediction_lies_between_the_filter_and_the_population() -> None:
    """With training runs the RUL is the linear pool of the particle filter and the training
    runs' similarity posterior: its median lies between theirs; w = 0 is the filter alone."""
    from dataclasses import replace

    from pcm_phm.prognosis.baselines import predict_along
    from pcm_phm.records.monitor import population_filter

    train = [RecordedRun(f"r{s}", *_run(seed=s)) for s in (11, 12, 13, 14)]
    prior = learn_prior(train, FAIL_PA, CFG)
    t, dp = _run(seed=6)
    pooled = Monitor(FAIL_PA, prior, CFG, keep_distributions=True)
    rows = pooled.update(t, dp)
    alone = Monitor(FAIL_PA, prior, replace(CFG, population_weight=0.0), keep_distributions=True)
    rows0 = alone.update(t, dp)
    issued = [i for i, d in enumerate(pooled.distributions) if d is not None]
    assert len(issued) > 10
    horizon = CFG.horizon_factor * float(prior.lives.max())
    sim = predict_along(population_filter(prior, float(t[0]), horizon), pooled.blocks.time,
                        pooled.blocks.dp_pa, rows["time"].to_numpy()[issued])  # fmt: skip
    for i, s in zip(issued, sim, strict=True):
        pf = pooled.physics_distributions[i]
        assert pf is not None
        lo, hi = sorted((pf.median, min(s.median, horizon)))
        assert lo - 1e-9 <= rows["rul_median"].iloc[i] <= hi + 1e-9
        # the filter alone (w = 0) is the pooled run's own filter: the same draws
        assert rows0["rul_median"].iloc[i] == pytest.approx(pf.median)
    assert all(d is None for d in alone.physics_distributions)
    with pytest.raises(InputError, match="population_weight"):
        AssessConfig(population_weight=1.5)
