"""Particle filter, resamplers, long-term prediction and RUL distributions on synthetic data."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from pcm_phm.errors import InputError
from pcm_phm.prognosis import (
    RESAMPLERS,
    DegradationModel,
    HazardZone,
    KernelRandom,
    MeasurementModel,
    OcclusionModel,
    ParticleFilter,
    RULDistribution,
    get_resampler,
    weighted_quantile,
)
from pcm_phm.prognosis.filter import log_normalise

SIGMA_Z = 0.1


def linear_mm(sigma: float = SIGMA_Z) -> MeasurementModel:
    """z = 1 + 2 d + N(0, sigma^2)."""
    return MeasurementModel(np.array([0.0, 2.0]), np.array([1.0, 5.0]), np.full(2, sigma))


def model(**kw: object) -> OcclusionModel:
    base: dict[str, object] = dict(hazard_zone=HazardZone(0.9, 1.1), growth_gsd=1.5)
    base.update(kw)
    return OcclusionModel(linear_mm(), **base)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", sorted(RESAMPLERS))
def test_resampler_unbiased_counts(name: str) -> None:
    rng = np.random.default_rng(3)
    n = 40
    w = rng.gamma(0.5, size=n)
    w /= w.sum()
    resample = get_resampler(name)
    reps = 3000
    counts = np.zeros(n)
    for _ in range(reps):
        idx = resample(w, rng)
        assert idx.shape == (n,) and idx.min() >= 0 and idx.max() < n
        counts += np.bincount(idx, minlength=n)
    # The total count of particle i over the repetitions is Binomial(reps·n, w_i) for multinomial
    # resampling; the other schemes have a smaller variance. Each count must lie inside the
    # binomial's central 1 − 1e-6 interval (exact, also for weights far below 1/n, where a
    # normal-approximation bound is broken by a single draw).
    lo = stats.binom.ppf(5e-7, reps * n, w)
    hi = stats.binom.isf(5e-7, reps * n, w)
    assert np.all((counts >= lo) & (counts <= hi))
    assert np.allclose(counts / reps, n * w, atol=0.1)


def test_systematic_and_residual_keep_deterministic_part() -> None:
    w = np.array([0.5, 0.3, 0.2])
    rng = np.random.default_rng(0)
    for name in ("systematic", "residual", "stratified"):
        for _ in range(50):
            c = np.bincount(get_resampler(name)(w, rng), minlength=3)
            assert np.all(c >= np.floor(3 * w) - (name == "stratified"))
    assert np.all(np.bincount(get_resampler("residual")(np.array([0.5, 0.5]), rng)) == 1)


def test_unknown_resampler_is_input_error() -> None:
    with pytest.raises(InputError, match="systematic"):
        ParticleFilter(model(), 10, resampler="bogus")


def test_log_normalise_survives_tiny_likelihoods() -> None:
    lw, lse = log_normalise(np.array([-1e5, -1e5 - 1.0, -2e5]))
    w = np.exp(lw)
    assert np.isclose(w.sum(), 1.0) and w[0] / w[1] == pytest.approx(np.e)
    assert lse == pytest.approx(-1e5 + np.log(1 + np.exp(-1.0)))


def test_models_implement_the_interface() -> None:
    m = model()
    assert isinstance(m, DegradationModel)
    assert m.states == ("clogging", "growth_per_fh", "unit_bias", "offset_bias")
    assert m.n_states == 4 and m.inputs == () and m.events == ("failure",)


def test_a_model_missing_an_equation_cannot_be_built() -> None:
    class NoDynamics(DegradationModel):
        states = ("d",)

    with pytest.raises(TypeError, match="next_state"):
        NoDynamics()  # type: ignore[abstract]


def simulate_truth(
    rng: np.random.Generator, g: float, n: int, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    t = dt * np.arange(1, n + 1)
    d = g * t
    return t, 1.0 + 2.0 * d + SIGMA_Z * rng.standard_normal(n)


def run_filter(seed: int, n_meas: int = 40, dt: float = 10.0, n_particles: int = 500):
    rng = np.random.default_rng(100 + seed)
    t, z = simulate_truth(rng, 1e-3, n_meas, dt)
    pf = ParticleFilter(model(), n_particles, seed=seed)
    ests = []
    for zk in z:
        pf.step(zk, dt)
        ests.append(pf.estimate())
    return pf, t, ests


def test_filter_tracks_linear_truth() -> None:
    pf, t, ests = run_filter(1)
    d_true = 1e-3 * t
    err = np.array([e.mean[0] for e in ests]) - d_true
    sd = np.array([e.std[0] for e in ests])
    assert abs(err[-1]) < 3 * sd[-1] + 0.01
    assert np.mean(np.abs(err[10:])) < 0.03
    assert ests[-1].mean[1] == pytest.approx(1e-3, rel=0.25)
    assert ests[-1].as_dict()["clogging"] == pytest.approx(ests[-1].mean[0])


def test_same_seed_identical_output() -> None:
    a, _, ea = run_filter(7, n_meas=10, n_particles=200)
    b, _, eb = run_filter(7, n_meas=10, n_particles=200)
    np.testing.assert_array_equal(a.particles, b.particles)
    da, db = a.predict(3000, 5.0), b.predict(3000, 5.0)
    np.testing.assert_array_equal(da.time_of_event, db.time_of_event)
    c, _, _ = run_filter(8, n_meas=10, n_particles=200)
    assert not np.array_equal(a.particles, c.particles)


def test_rul_median_converges_to_truth() -> None:
    rng = np.random.default_rng(5)
    dt, g = 10.0, 1e-3
    t, z = simulate_truth(rng, g, 95, dt)
    pf = ParticleFilter(model(), 800, seed=2)
    errs = []
    for tk, zk in zip(t, z, strict=True):
        pf.step(zk, dt)
        if tk in (200.0, 500.0, 800.0, 900.0):
            dist = pf.predict(5000, 5.0)
            errs.append(abs(dist.median - (1.0 / g - tk)))
    # absolute error [fh] shrinks as the end of life approaches
    assert errs[1] < 0.25 * 500 and errs[2] < 0.25 * 200 and errs[3] < 0.5 * 100
    assert errs[3] < errs[0] and errs[2] < errs[0]


def test_ess_trigger_skips_resampling_with_flat_likelihood() -> None:
    flat = MeasurementModel(np.array([0.0, 2.0]), np.array([1.0, 1.0 + 1e-9]), np.full(2, 1e3))
    m = model().replace(measurement=flat)
    pf = ParticleFilter(m, 100, ess_threshold=0.5, seed=0)
    pf.step(1.0, 1.0)
    assert not pf.resampled and pf.last_ess == pytest.approx(100, rel=1e-3)
    pf2 = ParticleFilter(model(), 100, ess_threshold=None, seed=0)
    pf2.step(1.0, 1.0)
    assert pf2.resampled


def deterministic_pf(d0: float, g: float, hz: HazardZone, n: int = 2000) -> ParticleFilter:
    m = OcclusionModel(
        linear_mm(), hz, growth_median_per_fh=g, growth_gsd=1.0, growth_noise_std=0.0,
        degradation_noise_std=0.0, d0=d0, d0_std=1e-12,
    )  # fmt: skip
    return ParticleFilter(m, n, seed=4)


def test_first_passage_uniform_hazard_analytic() -> None:
    """d = 0.5 + 1e-3 t, threshold ~ U(0.9, 1.1): ToE ~ U(400, 600), median 500."""
    pf = deterministic_pf(0.5, 1e-3, HazardZone(0.9, 1.1))
    dist = pf.predict(2000, 7.0)  # coarse step: interpolation inside steps keeps it exact
    assert dist.censored_fraction == 0
    assert dist.median == pytest.approx(500, abs=6)
    assert dist.percentile(5.0) == pytest.approx(410, abs=6)
    assert dist.percentile(95.0) == pytest.approx(590, abs=6)
    assert dist.prob_in(400, 450) == pytest.approx(0.25, abs=0.04)
    assert dist.mean == pytest.approx(500, abs=6)


def test_orchard_sum_matches_uniform_band_on_deterministic_paths() -> None:
    pf = deterministic_pf(0.5, 1e-3, HazardZone(0.9, 1.1), n=200)
    dist = pf.predict(2000, 2.0, method="orchard")
    assert dist.method == "orchard"
    assert dist.median == pytest.approx(500, abs=4)
    assert dist.prob_in(0, 399) == 0.0 and dist.prob_in(601, 2000) == 0.0


def test_threshold_sampling_equivalent_to_hazard_test() -> None:
    hz = HazardZone(0.9, 1.1)
    m = model(hazard_zone=hz)
    rng = KernelRandom(0)
    theta = m.hazard_zone.sample(20000, rng)
    d = np.full((20000, 2), 0.95)
    assert np.mean(theta <= 0.95) == pytest.approx(float(m.hazard(d)[0]), abs=0.01)


def test_censored_samples_give_infinite_mean() -> None:
    pf = deterministic_pf(0.1, 1e-4, HazardZone(0.9, 1.1), n=50)
    dist = pf.predict(100, 10.0)
    assert dist.censored_fraction == 1.0 and dist.mean == np.inf and dist.median == np.inf


def test_interval_coverage_about_90_percent_over_seeds() -> None:
    """Truth drawn from the model itself: the 90 % RUL interval covers it about 90 % of the time."""
    m = model(growth_gsd=1.6, growth_noise_std=0.01, degradation_noise_std=2e-3)
    hits = []
    for seed in range(60):
        rng = KernelRandom(1000 + seed)
        x = m.initial(1, rng)
        theta = m.hazard_zone.sample(1, rng)[0]
        pf = ParticleFilter(m, 300, seed=seed)
        dt = 10.0
        for _ in range(30):
            x = m.next_state(x, None, dt, rng)
            pf.step(1 + 2 * x[0, 0] + SIGMA_Z * rng.standard_normal(), dt)
        t, toe = pf.time, np.inf
        while t < pf.time + 20000:
            x = m.next_state(x, None, 1.0, rng)
            t += 1.0
            if x[0, 0] >= theta:
                toe = t
                break
        dist = pf.predict(20000, 5.0)
        lo, hi = dist.percentile([5.0, 95.0])
        hits.append(lo <= toe - pf.time <= hi)
    assert 0.78 <= np.mean(hits) <= 0.99


def test_rul_distribution_statistics_hand_case() -> None:
    d = RULDistribution(10.0, np.array([30.0, 20.0, 40.0, np.inf]), np.array([1.0, 1.0, 1.0, 1.0]))
    assert d.censored_fraction == 0.25 and d.mean == np.inf
    assert d.median == 20.0  # samples 10, 20, 30, inf: inverted CDF at 0.5
    assert d.percentile(75.0) == 30.0
    assert d.prob_in(10.0, 20.0) == 0.5
    assert d.cdf(25.0) == 0.5
    e = RULDistribution(0.0, np.array([1.0, 3.0]), np.array([1.0, 3.0]))
    assert e.mean == pytest.approx(2.5) and e.std == pytest.approx(np.sqrt(0.75))
    with pytest.raises(InputError):
        e.percentile(120)


def test_column_quantiles_and_cached_sort_equal_the_one_at_a_time_ones() -> None:
    """weighted_quantile_columns (one sort for all columns) and RULDistribution's cached sort
    give the numbers of weighted_quantile on each column, ties and unequal weights included."""
    from pcm_phm.prognosis.rul import weighted_quantile_columns

    rng = np.random.default_rng(0)
    v = np.round(rng.random((301, 3, 4)), 2)  # many ties
    v[:, 0, 3] = 0.5  # one constant column
    w = rng.random(301)
    p = np.array([0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0])
    q = weighted_quantile_columns(v, w, p)
    assert q.shape == (p.size, 3, 4)
    for i in range(3):
        for j in range(4):
            np.testing.assert_array_equal(q[:, i, j], weighted_quantile(v[:, i, j], w, p))
    toe = np.where(rng.random(301) < 0.1, np.inf, np.round(100.0 * rng.random(301)))
    d = RULDistribution(5.0, toe, w)
    pct = 100.0 * p
    np.testing.assert_array_equal(d.percentile(pct), weighted_quantile(d.samples, d.weights, p))
    assert d.median == weighted_quantile(d.samples, d.weights, 0.5)
    r = np.array([-1.0, 0.0, 10.0, 50.0, 94.0, 1e9])
    order = np.argsort(d.samples, kind="stable")
    cw = np.cumsum(d.weights[order])
    k = np.searchsorted(d.samples[order], r, side="right")
    np.testing.assert_array_equal(d.cdf(r), np.where(k > 0, cw[np.maximum(k - 1, 0)], 0.0))
