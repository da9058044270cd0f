"""The one random stream, the compiled resampling schemes, and each compiled kernel against the
generic path built on ``next_state`` (same draws where the order is the same, same law otherwise)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from pcm_phm.errors import InputError
from pcm_phm.prognosis import (
    RESAMPLERS,
    DegradationModel,
    ExponentialHIModel,
    HazardZone,
    KernelRandom,
    MeasurementModel,
    OcclusionModel,
    ParticleFilter,
)
from pcm_phm.prognosis.prediction import march
from pcm_phm.prognosis.resampling import SCHEME_CODES, resample_indices
from pcm_phm.prognosis.rng import normals


def test_ziggurat_normals_are_standard_normal() -> None:
    z = normals(KernelRandom(0).state, 200_000)
    assert abs(z.mean()) < 0.01 and abs(z.var() - 1.0) < 0.01
    assert stats.kstest(z, "norm").pvalue > 1e-3
    tail = np.mean(np.abs(z) > 3.5)  # the tail beyond R = 3.44 is sampled separately
    assert tail == pytest.approx(2 * stats.norm.sf(3.5), rel=0.3)


def test_stream_is_reproducible_and_numpy_like() -> None:
    a, b = KernelRandom(5), KernelRandom(5)
    np.testing.assert_array_equal(a.standard_normal(4), b.standard_normal(4))
    assert not np.array_equal(a.standard_normal(4), KernelRandom(6).standard_normal(4))
    u = a.random((3, 5))
    assert u.shape == (3, 5) and np.all((u >= 0) & (u < 1))
    k = a.integers(0, 3, size=30_000)
    assert set(np.unique(k)) == {0, 1, 2}
    assert stats.chisquare(np.bincount(k)).pvalue > 1e-3
    assert isinstance(a.standard_normal(), float) and isinstance(a.integers(4), int)
    child = a.spawn()
    assert not np.array_equal(child.state, a.state)


@pytest.mark.parametrize("name", sorted(SCHEME_CODES))
def test_compiled_resampling_is_unbiased(name: str) -> None:
    w = np.array([0.05, 0.5, 0.2, 0.25])
    st = KernelRandom(1).state
    n_rep = 4000
    counts = np.zeros(4)
    for _ in range(n_rep):
        idx = resample_indices(np.repeat(w, 25) / 25, SCHEME_CODES[name], st)
        assert idx.size == 100 and idx.min() >= 0 and idx.max() < 100
        counts += np.bincount(idx // 25, minlength=4)
    np.testing.assert_allclose(counts / n_rep / 100, w, atol=0.01)
    if name in ("systematic", "residual"):  # each particle gets ⌊nw⌋ or more copies
        idx = resample_indices(w, SCHEME_CODES[name], st)
        assert np.all(np.bincount(idx, minlength=4) >= np.floor(4 * w))


@pytest.mark.parametrize("name", sorted(SCHEME_CODES))
def test_registry_is_the_compiled_scheme_on_the_same_stream(name: str) -> None:
    w = np.random.default_rng(2).dirichlet(np.ones(50))
    a, b = KernelRandom(9), KernelRandom(9)
    np.testing.assert_array_equal(
        RESAMPLERS[name](w, a), resample_indices(w, SCHEME_CODES[name], b.state)
    )
    np.testing.assert_array_equal(a.state, b.state)


def test_unknown_scheme_code_is_refused_in_compiled_code() -> None:
    with pytest.raises(ValueError, match="scheme"):
        resample_indices(np.full(4, 0.25), 9, KernelRandom(0).state)


def _model(**kw: object) -> OcclusionModel:
    mm = MeasurementModel(np.array([0.0, 2.0]), np.array([1.0, 5.0]), np.full(2, 0.1))
    base: dict[str, object] = dict(growth_gsd=2.0, d0_std=0.02)
    base.update(kw)
    return OcclusionModel(mm, HazardZone(1.0, 1.0), **base)  # type: ignore[arg-type]


def _data() -> np.ndarray:
    t = 10.0 * np.arange(1, 41)
    return 1.0 + 2.0 * t / 1000.0 + 0.1 * np.random.default_rng(0).standard_normal(t.size)


@pytest.mark.parametrize("kw", [{}, {"bias_noise_std": 0.01, "unit_bias_std": 0.3}])
def test_fused_step_gives_the_generic_steps_draws(kw: dict[str, float]) -> None:
    """Same seed: the fused compiled step (no innovations) and next_state → likelihood →
    resampling (with innovations) give identical particles, weights and evidence."""
    runs = []
    for innovations in (False, True):
        pf = ParticleFilter(_model(**kw), 500, seed=4, innovations=innovations)
        for zk in _data():
            pf.step(zk, 10.0)
        runs.append(pf)
    a, b = runs
    np.testing.assert_array_equal(a.particles, b.particles)
    np.testing.assert_array_equal(a.log_weights, b.log_weights)
    assert a.log_evidence == b.log_evidence and b.last_innovation is not None
    assert a.estimate().mean[0] == pytest.approx(0.4, abs=0.05)  # truth d = 0.4 at 400 fh


def test_fused_step_equals_the_interface_default_step() -> None:
    """OcclusionModel.filter_step against DegradationModel.filter_step (the default built on
    next_state and log_likelihood) from the same particles and stream state."""
    m = _model(bias_noise_std=0.02)
    x = m.initial(300, KernelRandom(0))
    lw = np.full(300, -np.log(300))
    for ess_frac in (0.0, 0.5):
        a, b = KernelRandom(7), KernelRandom(7)
        fused = m.filter_step(x, lw.copy(), 1.3, None, 10.0, 0, ess_frac, a)
        generic = DegradationModel.filter_step(m, x, lw.copy(), 1.3, None, 10.0, 0, ess_frac, b)
        np.testing.assert_allclose(fused.particles, generic.particles, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fused.log_weights, generic.log_weights, atol=1e-9)
        assert fused.resampled == generic.resampled


def test_fused_step_resamples_only_below_ess_threshold_and_is_seeded() -> None:
    runs = []
    for _ in range(2):
        pf = ParticleFilter(_model(), 300, ess_threshold=0.5, seed=3, innovations=False)
        for k in range(1, 21):
            pf.step(1.0 + 2e-3 * 10 * k, 10.0)
            assert pf.resampled == (pf.last_ess < 0.5 * 300)
        runs.append(pf.particles.copy())
    np.testing.assert_array_equal(runs[0], runs[1])


def test_compiled_propagation_is_the_interface_default() -> None:
    """OcclusionModel.propagate (one compiled call) against DegradationModel.propagate (repeated
    next_state) from the same particles and stream state, with a drifting bias: identical."""
    m = _model(bias_noise_std=0.02, unit_bias_std=0.3, growth_noise_std=0.05)
    x = m.initial(300, KernelRandom(0))[::2]  # not contiguous
    a, b = KernelRandom(5), KernelRandom(5)
    fast = m.propagate(x, None, 5.0, 37, a)
    generic = DegradationModel.propagate(m, x, None, 5.0, 37, b)
    assert fast.shape == (37, 150, 4)
    np.testing.assert_array_equal(fast, generic)
    np.testing.assert_array_equal(a.state, b.state)  # the same number of draws
    assert m.propagate(x, None, 5.0, 0, a).shape == (0, 150, 4)


def test_compiled_first_passage_has_the_generic_law() -> None:
    """The occlusion model's compiled first passage against the interface's generic one (march on
    next_state, hazard interpolation): two-sample KS on the ToE over 4000 particles, level 1e-3."""
    m = _model(growth_gsd=1.3, growth_noise_std=0.05, degradation_noise_std=2e-3).replace(
        hazard_zone=HazardZone(0.9, 1.1)
    )
    x = m.initial(4000, KernelRandom(1))
    x[:, 0] = 0.3
    rng = KernelRandom(2)
    q = rng.random(4000)
    fast = m.first_passage(x, q, 0.0, 5.0, 2000, rng)
    generic = DegradationModel.first_passage(m, x, q, 0.0, 5.0, 2000, KernelRandom(3))
    censored = [np.mean(~np.isfinite(a)) for a in (fast, generic)]
    assert abs(censored[0] - censored[1]) < 4 * np.sqrt(2 * 0.05 / 4000) and censored[0] < 0.1
    horizon = 5.0 * 2000  # censored ToE (inf) compared at the horizon
    assert stats.ks_2samp(np.minimum(fast, horizon), np.minimum(generic, horizon)).pvalue > 1e-3
    assert np.median(fast) == pytest.approx(np.median(generic), rel=0.03)


def test_generic_model_runs_on_the_interface_defaults() -> None:
    hz = HazardZone(3.0, 3.0)
    model = ExponentialHIModel(hz, b_median=0.1, c_median=0.01, sigma_z=0.05)
    pf = ParticleFilter(model, 400, seed=1, innovations=False)
    for k in range(1, 31):
        pf.step(0.1 * np.exp(0.01 * 10 * k), 10.0)
    assert pf.estimate().mean[1] == pytest.approx(0.01, rel=0.2)
    dist = pf.predict(2000.0, 5.0)  # default first passage: march on next_state
    t_true = np.log(3.0 / 0.1) / 0.01  # HI = 0.1 e^{0.01 t} reaches 3 at 340 fh
    assert dist.median + pf.time == pytest.approx(t_true, rel=0.1)
    with pytest.raises(InputError, match="density"):
        pf.predict(2000.0, 5.0, method="orchard")  # a sharp threshold has no density
    q = np.full(pf.n_particles, 0.5)  # march = the default first passage, censored at the end
    res = march(model, pf.particles, pf.weights, q, pf.time, 5.0, 10, KernelRandom(0))
    assert np.all(np.isinf(res.time_of_event) | (res.time_of_event <= pf.time + 50.0))
