"""TemporalPool: the exponentially weighted, causal pool of successive RUL predictions."""

from __future__ import annotations

import numpy as np
import pytest

from pcm_phm.errors import InputError
from pcm_phm.prognosis.rul import RULDistribution
from pcm_phm.prognosis.smoothing import TemporalPool, compress


def _normal(t: float, toe_mean: float, sd: float = 10.0, n: int = 4000, seed: int = 0):
    rng = np.random.default_rng(seed)
    return RULDistribution(t, rng.normal(toe_mean, sd, n), np.full(n, 1.0 / n))


def test_beta_zero_returns_each_prediction_itself() -> None:
    d = _normal(0.0, 500.0)
    assert TemporalPool(0.0).update(d) is d


def test_the_pool_is_the_weighted_mixture_of_the_new_and_the_surviving_old() -> None:
    pool = TemporalPool(0.5, n_keep=8000)
    pool.update(_normal(0.0, 500.0, seed=1))
    pooled = pool.update(_normal(10.0, 700.0, seed=2))
    # half the mass near ToE 500, half near 700: the median between the two modes
    assert pooled.prob_in(500.0 - 10.0 - 40.0, 500.0 - 10.0 + 40.0) == pytest.approx(0.5, abs=0.01)
    assert 500.0 - 10.0 + 20.0 < pooled.median < 700.0 - 10.0 - 20.0
    # a third prediction: weights 0.5 (new), 0.25, 0.25 (older ones)
    third = pool.update(_normal(20.0, 900.0, seed=3))
    assert third.prob_in(900.0 - 20.0 - 40.0, 900.0 - 20.0 + 40.0) == pytest.approx(0.5, abs=0.01)
    assert third.prob_in(500.0 - 20.0 - 40.0, 500.0 - 20.0 + 40.0) == pytest.approx(0.25, abs=0.01)


def test_failures_before_now_are_ruled_out_of_the_old_predictions() -> None:
    pool = TemporalPool(0.5)
    old = RULDistribution(0.0, np.array([5.0, 50.0]), np.array([0.5, 0.5]))
    pool.update(old)
    new = RULDistribution(10.0, np.array([100.0]), np.array([1.0]))
    pooled = pool.update(new)
    # the unit runs at t = 10: the old mass at ToE 5 is gone, its mass at 50 takes all of beta
    assert pooled.prob_in(0.0, 1.0) == 0.0
    assert pooled.prob_in(39.0, 41.0) == pytest.approx(0.5)  # RUL 40 = ToE 50 - 10
    assert pooled.prob_in(89.0, 91.0) == pytest.approx(0.5)


def test_a_jump_of_the_prediction_moves_the_pooled_median_by_less() -> None:
    pool, raw = TemporalPool(0.5), []
    for k, mean in enumerate((1000.0, 1000.0, 1000.0, 3000.0)):  # the last one jumps
        d = _normal(25.0 * k, mean, seed=k)
        raw.append(d.median)
        out = pool.update(d)
    assert abs(out.median - raw[2]) < 0.9 * abs(raw[3] - raw[2])


def test_compress_keeps_the_quantiles_and_censored_mass() -> None:
    toe = np.concatenate([np.linspace(100.0, 200.0, 9000), np.full(1000, np.inf)])
    d = RULDistribution(0.0, toe, np.full(toe.size, 1e-4))
    c = compress(d, 500)
    assert c.time_of_event.size == 500
    assert c.censored_fraction == pytest.approx(0.1, abs=2e-3)
    assert c.median == pytest.approx(d.median, abs=0.5)


def test_bad_settings_and_out_of_order_predictions_are_refused() -> None:
    with pytest.raises(InputError, match="beta"):
        TemporalPool(1.0)
    pool = TemporalPool(0.5)
    pool.update(_normal(10.0, 500.0))
    with pytest.raises(InputError, match="t_prediction"):
        pool.update(_normal(5.0, 500.0))


def _around(
    t: float, median_rul: float, sd: float, n: int = 4000, seed: int = 0
) -> RULDistribution:
    rng = np.random.default_rng(seed)
    return RULDistribution(t, t + median_rul + sd * rng.standard_normal(n), np.full(n, 1.0 / n))


def test_a_step_the_data_do_not_explain_moves_the_median_by_at_most_max_step() -> None:
    pool = TemporalPool(0.3)
    first = pool.update(_around(0.0, 1000.0, 50.0))
    jump = _around(10.0, 5000.0, 50.0, seed=1)  # the new prediction 4000 h further
    free = TemporalPool(0.3)
    free.update(_around(0.0, 1000.0, 50.0))
    plain = free.update(jump)
    assert abs(plain.median - first.median) > 1000.0  # β alone lets it jump
    bounded = pool.update(jump, max_step=100.0)
    assert abs(bounded.median - first.median) <= 100.0 + 1e-6
    assert pool.bounded_steps == 1 and free.bounded_steps == 0
    # the least weight that bounds it: a little less on the old prediction breaks the bound
    again = TemporalPool(0.3)
    again.update(_around(0.0, 1000.0, 50.0))
    assert again.update(jump, max_step=100.0).median == pytest.approx(bounded.median)


def test_a_bound_within_reach_of_beta_changes_nothing_and_beta_max_caps_it() -> None:
    small = _around(10.0, 1030.0, 50.0, seed=2)
    a, b = TemporalPool(0.5), TemporalPool(0.5)
    a.update(_around(0.0, 1000.0, 50.0))
    b.update(_around(0.0, 1000.0, 50.0))
    assert a.update(small, max_step=100.0).median == b.update(small).median
    assert a.bounded_steps == 0
    capped = TemporalPool(0.5, beta_max=0.6)
    first = capped.update(_around(0.0, 1000.0, 50.0))
    out = capped.update(_around(10.0, 9000.0, 50.0, seed=3), max_step=10.0)
    assert abs(out.median - first.median) > 10.0  # beyond reach: the weight stops at beta_max
    with pytest.raises(InputError, match="max_step"):
        capped.update(_around(20.0, 900.0, 50.0), max_step=-1.0)
    with pytest.raises(InputError, match="beta_max"):
        TemporalPool(0.5, beta_max=0.4)


def test_survivors_beyond_the_band_never_make_the_move_larger() -> None:
    # the previous pooled median RUL 20 h at t = 0, half of its mass failing before the next
    # prediction at t = 10: its survivors' median is 290 h, far beyond the band on the other
    # side of the new prediction (2 h); beta_max would throw the median to 290 h, a weight just
    # above 0.5 brings it back to 10 h, the band's near edge
    toe = np.concatenate([np.full(49, 5.0), np.full(2, 20.0), np.full(49, 300.0)])
    old = RULDistribution(0.0, toe, np.full(toe.size, 1.0 / toe.size))
    new = RULDistribution(10.0, np.full(100, 12.0), np.full(100, 0.01))
    pool = TemporalPool(0.5)
    assert pool.update(old).median == 20.0
    free = TemporalPool(0.5)
    free.update(old)
    assert free.update(new).median == 2.0  # β alone: a move of 18 h
    out = pool.update(new, max_step=10.0)
    assert abs(out.median - 20.0) <= 10.0 + 1e-9 and pool.bounded_steps == 1


def test_spread_scales_each_percentile_about_the_median_and_keeps_the_censored() -> None:
    rng = np.random.default_rng(4)
    toe = np.concatenate([100.0 + rng.gamma(2.0, 60.0, 900), np.full(100, np.inf)])
    w = rng.uniform(0.5, 1.5, toe.size)
    d = RULDistribution(100.0, toe, w)
    s = d.spread(0.8)
    m = d.median
    assert s.median == pytest.approx(m, rel=1e-12)  # every RA is the same
    for q in (5.0, 25.0, 75.0, 90.0):
        assert s.percentile(q) == pytest.approx(m + 0.8 * (d.percentile(q) - m), rel=1e-12)
    assert s.censored_fraction == pytest.approx(d.censored_fraction)
    assert np.all(s.samples[np.isfinite(s.samples)] >= 0.0)  # RUL >= 0 stays >= 0
    assert (s.percentile(75.0) - s.percentile(25.0)) < (d.percentile(75.0) - d.percentile(25.0))
    assert d.spread(1.0) is d
    mostly_censored = RULDistribution(0.0, np.array([5.0, np.inf, np.inf]), np.ones(3))
    assert mostly_censored.spread(0.5) is mostly_censored  # no finite median to scale about
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(InputError, match="factor"):
            d.spread(bad)


def test_a_bad_spread_setting_names_its_field() -> None:
    from pcm_phm.pipeline import PipelineConfig
    from pcm_phm.pipeline.config import RUL_SPREAD

    assert PipelineConfig().rul_spread == RUL_SPREAD == 0.8  # chosen on the development fleet
    assert PipelineConfig(rul_spread=1.0).rul_spread == 1.0
    for bad in (0.0, -0.5, float("nan")):
        with pytest.raises(InputError, match="rul_spread"):
            PipelineConfig(rul_spread=bad)
