"""Generic health-indicator (HI) degradation model for recorded filter runs.

The health indicator is the filter differential pressure in log form, ``h = ln(dP/[Pa])``. It
follows a degradation *template* ``Y_k(u)`` (a non-decreasing log-dP curve of a template
"clock" u) run at an unknown, slowly varying speed r, with a small unknown level offset b:

    u_{t+dt}     = u_t + r_t·dt + sigma_u·sqrt(dt)·e1      (template clock [time unit])
    ln r_{t+dt}  = ln r_t + sigma_r·sqrt(dt)·e2             (random-walk speed)
    b_{t+dt}     = b_t + sigma_b·sqrt(dt)·e3                (level offset [-])
    k            switches to a uniformly drawn template with probability p_switch·dt,
                 keeping the fraction of life u/L_k (rejuvenates the discrete state)
    h            = Y_k(u) + b                                (log HI)
    z = dP_measured = exp(h) + v,   v ~ sigma·t_nu,  sigma^2 = sigma_a^2 + (sigma_rel·exp(h))^2

Because the clock integrates the speed, the likelihood of the whole run so far weighs each
(template, speed) pair: the filter is a sequential form of similarity-based prognosis with
time-warped templates (Wang et al., "A similarity-based prognostics approach for remaining
useful life estimation of engineered systems", PHM 2008). This matters for clogging filters:
the filter's life is set by the deposited particle mass, proportional to the filtrate volume
times the suspension concentration (cake filtration, dP ∝ α·c·V/A², Hermia 1982), so a run
with a higher concentration runs the *same* curve on a faster clock (on the PHME20 runs the
product concentration × time to clogging is constant within a few %). A slightly faster
clock shows in the slow phase as a slightly higher, steeper dP curve long before the knee;
the level offset is therefore kept small (otherwise it absorbs that signal).

- Weak default (no training data): one linear template ``Y(u) = u`` (unit slope), so
  ``h = b + u`` grows at the rate r [1/time unit]: plain exponential growth of dP with a
  random-walk rate; b starts at the run's first level.
- Trained: each run-to-failure training run gives one template, its block means smoothed
  (moving average), in log, made non-decreasing by isotonic regression, on its own time from the
  start of the run (a new filter at u = 0), extended past its end with its final slope. Then r is
  a dimensionless time-scale factor around 1 and b an offset around 0.

Failure (the hazard zone) is the first passage of ``h`` above ``ln(dP_fail)``.

Priors learnt from training runs (:func:`fit_hi_prior`): the templates and their lives, the
spread of the time scale (from the spread of the lives), the measurement noise (least squares of
the squared residuals about the smoothed curves on ``sigma_a^2 + sigma_rel^2 dP^2``, inflated
for model mismatch and for the correlation of the residuals), and the healthy baseline of the
detector (early part of each run).

Long-term prediction runs the same law per particle in compiled code
(:meth:`HIDegradationModel.first_passage`, the fast path of
:func:`pcm_phm.prognosis.filter.predict_time_of_event`), the crossing time interpolated linearly
in h inside the step.

State columns: ``u`` [time unit], ``log_rate`` [-], ``profile`` [index, stored as float],
``offset`` [-].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from pcm_phm.errors import InputError
from pcm_phm.prognosis.models import isotonic
from pcm_phm.records.blocks import Blocks, block_means

__all__ = [
    "Blocks",
    "block_means",
    "HIPrior",
    "HIDegradationModel",
    "default_prior",
    "fit_hi_prior",
]

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------------------------
# smoothing helpers
def moving_average(y: FloatArray, width: int) -> FloatArray:
    """Centred moving average over ``width`` points (shrinking at the ends)."""
    y = np.asarray(y, dtype=float)
    if width <= 1 or y.size == 0:
        return y.copy()
    c = np.concatenate([[0.0], np.cumsum(y)])
    half = width // 2
    i = np.arange(y.size)
    lo = np.maximum(i - half, 0)
    hi = np.minimum(i + half + 1, y.size)
    return (c[hi] - c[lo]) / (hi - lo)


# --------------------------------------------------------------------------------------------
# templates
@dataclass(frozen=True)
class Templates:
    """Degradation templates ``Y_k(u)`` [ln Pa] on a uniform clock grid ``u_m = m·du``.

    ``values[k, m]`` holds Y_k(u_m) (rows padded with their last value beyond ``n_points[k]``);
    beyond a template's last point it is extended linearly with ``end_slope[k]`` [1/time unit];
    before u = 0 it holds its first value. ``lives[k]`` is the clock at which the template
    crossed the training failure threshold [time unit] (0 for the linear default).
    """

    du: float
    values: FloatArray  # (K, M)
    n_points: NDArray[np.intp]  # (K,)
    end_slope: FloatArray  # (K,)
    lives: FloatArray  # (K,)

    @property
    def n_templates(self) -> int:
        return int(self.values.shape[0])

    def level(self, k: NDArray[np.intp], u: FloatArray) -> FloatArray:
        """Y_k(u) for each particle [ln Pa] (linear interpolation, linear extension)."""
        pos = np.maximum(u, 0.0) / self.du
        last = (self.n_points[k] - 1).astype(float)
        p = np.minimum(pos, last)
        i = np.minimum(np.floor(p), np.maximum(last - 1, 0)).astype(np.intp)
        f = p - i
        v0 = self.values[k, i]
        v1 = self.values[k, np.minimum(i + 1, self.values.shape[1] - 1)]
        y = v0 * (1.0 - f) + v1 * f
        return y + self.end_slope[k] * self.du * np.maximum(pos - last, 0.0)

    @staticmethod
    def linear() -> Templates:
        """One template ``Y(u) = u`` (plain exponential growth when r is the rate)."""
        return Templates(
            du=1.0,
            values=np.array([[0.0, 1.0]]),
            n_points=np.array([2], dtype=np.intp),
            end_slope=np.array([1.0]),
            lives=np.zeros(1),
        )


def template_from_run(
    blocks: Blocks,
    failure_dp_pa: float,
    smooth_blocks: int = 9,
    tail_blocks: int = 5,
    eol: float | None = None,
) -> tuple[FloatArray, float, float, FloatArray]:
    """Template of one run-to-failure run: ``(Y on the block grid, end slope, life, residuals)``.

    The end of life is ``eol`` (the first raw sample at or above ``failure_dp_pa``, in the run's
    time) when given, else the first block mean above it. Y is the moving average
    (``smooth_blocks``) of the block means up to the end of life, in log, made non-decreasing
    (isotonic regression), resampled on a uniform grid of the median block step from the run's
    first sample (``blocks.start``, u = 0, the new filter; the first block if unknown). With ``eol`` the curve is closed by the point (eol, ln dP_fail), so that a
    record which stops as soon as the rig reaches its threshold (only its last raw samples touch
    it; no block mean exceeds it) still gives a template whose life is its end of life. The end
    slope is the mean slope of the last ``tail_blocks`` grid points; residuals are block means
    minus the smoothed curve [Pa].
    """
    h_fail = float(np.log(failure_dp_pa))
    if eol is not None and np.isfinite(eol):
        end = int(np.searchsorted(blocks.time, eol, side="right")) - 1
        if end < 1:
            raise InputError("train", "run", "run-to-failure runs at least two blocks long")
    else:
        above = np.flatnonzero(blocks.dp_pa > failure_dp_pa)
        if above.size == 0:
            raise InputError(
                "train", "run", "run-to-failure training runs (dP must reach --failure-dp)"
            )
        end = int(above[0])
        eol = None
    t_start = float(blocks.time[0]) if blocks.start is None else float(blocks.start)
    t = blocks.time[: end + 1] - t_start
    z = blocks.dp_pa[: end + 1]
    smooth = moving_average(z, smooth_blocks)
    floor = 1e-3 * failure_dp_pa
    y = isotonic(np.log(np.maximum(smooth, floor)))
    du = float(np.median(np.diff(blocks.time)))
    if eol is not None:
        life_t = max(float(eol - t_start), float(t[-1]))
        if life_t > t[-1] + 1e-12 * du:
            t = np.r_[t, life_t]
            y = np.r_[y, max(float(y[-1]), h_fail)]
        else:
            y[-1] = max(float(y[-1]), h_fail)
    grid = np.arange(0.0, t[-1] + 0.5 * du, du)
    yg = np.interp(grid, t, y)
    n_tail = min(tail_blocks, yg.size - 1)
    slope = (yg[-1] - yg[-1 - n_tail]) / (n_tail * du) if n_tail > 0 else 0.0
    if eol is not None:
        life = float(eol - t_start)
    elif yg[-1] >= h_fail:
        life = float(np.interp(h_fail, yg, grid))
    else:
        life = float(grid[-1])
    return yg, float(max(slope, 0.0)), life, z - smooth


# --------------------------------------------------------------------------------------------
# the prior and the model
@dataclass(frozen=True)
class HIPrior:
    """Everything the HI model and the detector learn from training runs (or weak defaults).

    Attributes
    ----------
    templates : Templates
        Degradation templates Y_k(u) [ln Pa] (or the linear default).
    log_rate_mean, log_rate_std : float
        Prior of ln r [-] (r dimensionless with templates; [1/time unit] for the default).
    offset_mean, offset_std : float
        Prior of the level offset b [-] (the initial level ln(dP/[Pa]) for the default).
    sigma_u : float
        Clock noise density [sqrt(time unit)].
    sigma_log_rate, sigma_offset : float
        Random-walk densities of ln r and b [1/sqrt(time unit)].
    p_switch : float
        Template switching rate [1/time unit].
    sigma_a_pa, sigma_rel : float
        Measurement noise of a block mean: absolute [Pa] and relative [-] parts.
    nu : float
        Degrees of freedom of the Student-t measurement noise (robust to outlier blocks).
    baseline_dp_pa : ndarray or None
        Healthy block means [Pa] pooled from the training runs (detector baseline).
    block_dt : float
        Block length the prior was learnt with [time unit].
    n_train : int
        Number of training runs (0 for the weak default).
    reference_flow : float or None
        Median delivering flow of the training runs (flow unit of the files): the reference of
        the pump-off sample rejection.
    """

    templates: Templates
    log_rate_mean: float
    log_rate_std: float
    offset_mean: float
    offset_std: float
    sigma_u: float
    sigma_log_rate: float
    sigma_offset: float
    p_switch: float
    sigma_a_pa: float
    sigma_rel: float
    nu: float
    baseline_dp_pa: FloatArray | None
    block_dt: float
    n_train: int = 0
    reference_flow: float | None = None

    @property
    def lives(self) -> FloatArray:
        """Lives of the templates [time unit] (empty for the default)."""
        return self.templates.lives if self.n_train else np.zeros(0)

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready summary (without the template tables)."""
        return {
            "n_templates": self.templates.n_templates,
            "lives": self.lives.tolist(),
            "log_rate_mean": self.log_rate_mean,
            "log_rate_std": self.log_rate_std,
            "offset_mean": self.offset_mean,
            "offset_std": self.offset_std,
            "sigma_u": self.sigma_u,
            "sigma_log_rate": self.sigma_log_rate,
            "sigma_offset": self.sigma_offset,
            "p_switch": self.p_switch,
            "sigma_a_pa": self.sigma_a_pa,
            "sigma_rel": self.sigma_rel,
            "nu": self.nu,
            "block_dt": self.block_dt,
            "n_train": self.n_train,
            "reference_flow": self.reference_flow,
        }


def default_prior(first_blocks: Blocks, failure_dp_pa: float, duration: float) -> HIPrior:
    """Weak default prior for a run without training data, from its first blocks only.

    ``duration`` is the assumed life scale [time unit] (the :class:`~pcm_phm.records.monitor.Monitor`
    takes the baseline span over 0.15, the share of a life the baseline span is meant to be;
    never the recording's length). Level from the first blocks (spread 0.3 in ln); plain
    exponential growth at a rate of ln(dP_fail/dP_0) per ``duration``, log-normal with a spread
    of 1 (a factor e either way), whose log random-walks by 0.5 over ``duration``; noise from
    the first blocks' scatter.
    """
    z = first_blocks.dp_pa
    floor = 1e-3 * failure_dp_pa
    level = float(np.median(z)) if z.size else floor
    b0 = float(np.log(max(level, floor)))
    span = max(np.log(failure_dp_pa) - b0, 0.5)
    dur = max(duration, 1e-12)
    scatter = float(np.std(np.diff(z)) / np.sqrt(2.0)) if z.size > 2 else 0.05 * failure_dp_pa
    block_dt = float(np.median(np.diff(first_blocks.time))) if z.size > 1 else dur / 100.0
    return HIPrior(
        templates=Templates.linear(),
        log_rate_mean=float(np.log(span / dur)),
        log_rate_std=1.0,
        offset_mean=b0,
        offset_std=0.3,
        sigma_u=0.05 / np.sqrt(dur),  # the linear template's clock is the level itself
        sigma_log_rate=0.5 / np.sqrt(dur),
        sigma_offset=0.0,
        p_switch=0.0,
        sigma_a_pa=max(scatter, 1e-4 * failure_dp_pa),
        sigma_rel=0.05,
        nu=4.0,
        baseline_dp_pa=None,
        block_dt=block_dt,
        n_train=0,
    )


def fit_hi_prior(
    train_blocks: Sequence[Blocks],
    failure_dp_pa: float,
    baseline_fraction: float = 0.15,
    noise_inflation: float = 2.0,
    offset_std: float = 0.02,
    clock_noise: float = 0.02,
    rate_walk: float = 0.15,
    switch_per_life: float = 1.0,
    noise_from: str = "curvature",
    eols: Sequence[float] | None = None,
    reference_flow: float | None = None,
) -> HIPrior:
    """Learn the HI prior from run-to-failure training runs (block means, see :func:`block_means`).

    ``baseline_fraction`` is the early share of each run's life pooled into the healthy
    baseline; ``noise_inflation`` widens the fitted measurement noise for model mismatch and
    correlated residuals; ``offset_std`` is the prior spread of the level offset b [-];
    ``clock_noise`` and ``rate_walk`` are the clock spread and the ln r drift accumulated over a
    mean life (as fractions [-]); ``switch_per_life`` template switches per mean life.

    The measurement noise is fitted as ``E[e^2] = sigma_a^2 + sigma_rel^2 dP^2`` (least
    squares) on ``noise_from``: ``"curvature"`` (default) the second differences of the block
    means, ``e_j = z_j − (z_{j−1} + z_{j+1})/2`` with variance 1.5·sigma^2 for white noise and
    a bias of only a quarter of the curve's second difference; ``"smooth"`` the residuals about
    the moving-average template (biased upwards where the curve bends, at the knee). The
    defaults were chosen by leave-one-condition-out on the PHME20 training runs.
    ``eols`` are the runs' ends of life from their raw samples (see :func:`template_from_run`);
    ``reference_flow`` is kept in the prior for the pump-off sample rejection.
    """
    if len(train_blocks) == 0:
        raise InputError("train", [], "at least one run-to-failure training run")
    if noise_from not in ("curvature", "smooth"):
        raise InputError("noise_from", noise_from, "'curvature' or 'smooth'")
    curves, slopes, lives, res2, pred2, base, dts = [], [], [], [], [], [], []
    if eols is not None and len(eols) != len(train_blocks):
        raise InputError(
            "eols", len(eols), f"one end of life per training run ({len(train_blocks)})"
        )
    for j, b in enumerate(train_blocks):
        yg, slope, life, res = template_from_run(
            b, failure_dp_pa, eol=None if eols is None else float(eols[j])
        )
        curves.append(yg)
        slopes.append(slope)
        lives.append(life)
        n = res.size
        smooth = b.dp_pa[:n] - res
        if noise_from == "curvature":  # second differences: blind to the smooth curve's bend
            z = b.dp_pa[:n]
            e = z[1:-1] - 0.5 * (z[:-2] + z[2:])
            res2.append(e**2 / 1.5)
            pred2.append(smooth[1:-1] ** 2)
        else:
            res2.append(res**2)
            pred2.append(smooth**2)
        t_start = float(b.time[0]) if b.start is None else float(b.start)
        base.append(b.dp_pa[:n][(b.time[:n] - t_start) <= baseline_fraction * life])
        dts.append(float(np.median(np.diff(b.time))))
    du = float(np.median(dts))
    m = max(c.size for c in curves)
    values = np.vstack([np.pad(c, (0, m - c.size), mode="edge") for c in curves])
    r2, p2 = np.concatenate(res2), np.concatenate(pred2)
    coef, *_ = np.linalg.lstsq(np.column_stack([np.ones_like(p2), p2]), r2, rcond=None)
    var_a = max(float(coef[0]), 1e-8 * failure_dp_pa**2)
    var_rel = max(float(coef[1]), 1e-6)
    log_lives = np.log(np.asarray(lives))
    spread = float(np.std(log_lives)) if len(lives) > 1 else 0.2
    mean_life = float(np.exp(log_lives.mean()))
    return HIPrior(
        templates=Templates(
            du=du,
            values=values,
            n_points=np.array([c.size for c in curves], dtype=np.intp),
            end_slope=np.asarray(slopes, dtype=float),
            lives=np.asarray(lives, dtype=float),
        ),
        log_rate_mean=0.0,
        log_rate_std=max(1.5 * spread, 0.15),
        offset_mean=0.0,
        offset_std=offset_std,
        sigma_u=clock_noise * np.sqrt(mean_life),
        sigma_log_rate=rate_walk / np.sqrt(mean_life),
        sigma_offset=0.5 * offset_std / np.sqrt(mean_life),
        p_switch=switch_per_life / mean_life,
        sigma_a_pa=noise_inflation * float(np.sqrt(var_a)),
        sigma_rel=noise_inflation * float(np.sqrt(var_rel)),
        nu=4.0,
        baseline_dp_pa=np.concatenate(base),
        block_dt=du,
        n_train=len(train_blocks),
        reference_flow=reference_flow,
    )


@njit(cache=True, inline="always")
def _level1(
    k: int,
    u: float,
    du: float,
    values: FloatArray,
    n_points: NDArray[np.intp],
    end_slope: FloatArray,
) -> float:
    """Y_k(u) of one particle (same as :meth:`Templates.level`)."""
    pos = max(u, 0.0) / du
    last = float(n_points[k] - 1)
    p = min(pos, last)
    i = int(min(math.floor(p), max(last - 1.0, 0.0)))
    f = p - i
    y = values[k, i] * (1.0 - f) + values[k, min(i + 1, values.shape[1] - 1)] * f
    return y + end_slope[k] * du * max(pos - last, 0.0)


@njit(cache=True)
def _hi_first_passage(
    x: FloatArray,
    t0: float,
    dt: float,
    n_steps: int,
    h_fail: float,
    du: float,
    values: FloatArray,
    n_points: NDArray[np.intp],
    end_slope: FloatArray,
    lives: FloatArray,
    sigma_u: float,
    sigma_log_rate: float,
    sigma_offset: float,
    p_switch: float,
    rng: np.random.Generator,
) -> FloatArray:
    """Per particle: the transition law of :class:`HIDegradationModel` stepped until
    h = Y_k(u) + b ≥ h_fail; ToE linearly interpolated in h inside the step (inf if not reached)."""
    n = x.shape[0]
    n_tpl = values.shape[0]
    toe = np.full(n, np.inf)
    sq = math.sqrt(dt)
    p_step = p_switch * dt
    for j in range(n):
        u, lr, k, b = x[j, 0], x[j, 1], int(x[j, 2]), x[j, 3]
        h_prev = _level1(k, u, du, values, n_points, end_slope) + b
        if h_prev >= h_fail:
            toe[j] = t0
            continue
        for s in range(n_steps):
            u = u + math.exp(lr) * dt + sigma_u * sq * rng.standard_normal()
            lr = lr + sigma_log_rate * sq * rng.standard_normal()
            if sigma_offset > 0:
                b = b + sigma_offset * sq * rng.standard_normal()
            if p_step > 0 and n_tpl > 1 and rng.random() < p_step:
                new = min(int(rng.random() * n_tpl), n_tpl - 1)
                u = u * lives[new] / lives[k]
                k = new
            h = _level1(k, u, du, values, n_points, end_slope) + b
            if h >= h_fail:
                frac = (h_fail - h_prev) / (h - h_prev) if h > h_prev else 1.0
                toe[j] = t0 + dt * (s + min(max(frac, 0.0), 1.0))
                break
            h_prev = h
    return toe


class HIDegradationModel:
    """The HI model of the module docstring, for :class:`pcm_phm.prognosis.filter.ParticleFilter`.

    Parameters
    ----------
    prior : HIPrior
        Initial-state prior, templates and noise levels.
    failure_dp_pa : float
        Failure threshold on dP [Pa] (hazard zone: dP at or above it).
    healthy_dp_pa : float, optional
        dP of a new filter [Pa], the ``event_state`` = 1 reference.
    """

    n_states = 4
    state_names = ("u", "log_rate", "profile", "offset")

    def __init__(
        self, prior: HIPrior, failure_dp_pa: float, healthy_dp_pa: float | None = None
    ) -> None:
        if not failure_dp_pa > 0:
            raise InputError("failure_dp", failure_dp_pa, "a positive pressure")
        self.prior = prior
        self.failure_dp_pa = float(failure_dp_pa)
        self.h_fail = float(np.log(failure_dp_pa))
        tpl = prior.templates
        y0 = float(np.mean(tpl.values[:, 0])) + prior.offset_mean
        healthy = float(np.exp(y0)) if healthy_dp_pa is None else float(healthy_dp_pa)
        self.healthy_dp_pa = min(healthy, 0.99 * self.failure_dp_pa)
        lives = np.asarray(tpl.lives, dtype=float)
        self._lives = np.where(lives > 0, lives, 1.0)

    def log_hi(self, x: FloatArray) -> FloatArray:
        """h = Y_k(u) + b of each particle [ln Pa]."""
        k = x[:, 2].astype(np.intp)
        return self.prior.templates.level(k, x[:, 0]) + x[:, 3]

    def degradation(self, x: FloatArray) -> FloatArray:
        """dP of each particle [Pa]."""
        return np.exp(self.log_hi(x))

    def initial(self, n: int, rng: np.random.Generator) -> FloatArray:
        p = self.prior
        x = np.empty((n, 4))
        x[:, 0] = 0.0  # a new filter at the start of the run
        x[:, 1] = p.log_rate_mean + p.log_rate_std * rng.standard_normal(n)
        x[:, 2] = rng.integers(0, p.templates.n_templates, size=n)
        x[:, 3] = p.offset_mean + p.offset_std * rng.standard_normal(n)
        return x

    def transition(self, x: FloatArray, dt: float, rng: np.random.Generator) -> FloatArray:
        p = self.prior
        n = x.shape[0]
        out = x.copy()
        sq = np.sqrt(dt)
        out[:, 0] = x[:, 0] + np.exp(x[:, 1]) * dt + p.sigma_u * sq * rng.standard_normal(n)
        out[:, 1] = x[:, 1] + p.sigma_log_rate * sq * rng.standard_normal(n)
        if p.sigma_offset > 0:
            out[:, 3] = x[:, 3] + p.sigma_offset * sq * rng.standard_normal(n)
        k_t = p.templates.n_templates
        if p.p_switch > 0 and k_t > 1:
            switch = np.flatnonzero(rng.random(n) < p.p_switch * dt)
            if switch.size:
                old = out[switch, 2].astype(np.intp)
                new = rng.integers(0, k_t, size=switch.size)
                out[switch, 0] *= self._lives[new] / self._lives[old]
                out[switch, 2] = new
        return out

    def measurement_moments(self, x: FloatArray, z: object) -> tuple[FloatArray, FloatArray]:
        mean = np.exp(self.log_hi(x))
        std = np.sqrt(self.prior.sigma_a_pa**2 + (self.prior.sigma_rel * mean) ** 2)
        return mean, std

    def log_likelihood(self, x: FloatArray, z: object) -> FloatArray:
        mean, std = self.measurement_moments(x, z)
        zz = float(np.asarray(z, dtype=float))
        u2 = ((zz - mean) / std) ** 2
        nu = self.prior.nu
        if not np.isfinite(nu):
            return -0.5 * u2 - np.log(std)
        return -0.5 * (nu + 1.0) * np.log1p(u2 / nu) - np.log(std)

    def event_state(self, x: FloatArray) -> FloatArray:
        dp = np.exp(self.log_hi(x))
        es = (self.failure_dp_pa - dp) / (self.failure_dp_pa - self.healthy_dp_pa)
        return np.clip(es, 0.0, 1.0)

    def hazard(self, x: FloatArray) -> FloatArray:
        return (self.log_hi(x) >= self.h_fail).astype(float)

    def first_passage(
        self,
        x: FloatArray,
        u: FloatArray,
        t0: float,
        dt: float,
        n_steps: int,
        rng: np.random.Generator,
    ) -> FloatArray:
        """Compiled first passage of h above ln(dP_fail): ToE of each particle [time unit].

        Same law as repeated :meth:`transition`; the hazard is a step at h_fail, so the hazard
        draws ``u`` do not matter; the crossing is interpolated linearly in h inside the step;
        ``inf`` when not reached within ``n_steps`` steps of ``dt``.
        """
        p = self.prior
        tpl = p.templates
        return _hi_first_passage(  # type: ignore[no-any-return]
            np.ascontiguousarray(x, dtype=np.float64), float(t0), float(dt), int(n_steps),
            self.h_fail, float(tpl.du), np.ascontiguousarray(tpl.values, dtype=np.float64),
            np.ascontiguousarray(tpl.n_points, dtype=np.intp),
            np.ascontiguousarray(tpl.end_slope, dtype=np.float64), self._lives,
            float(p.sigma_u), float(p.sigma_log_rate), float(p.sigma_offset), float(p.p_switch),
            rng,
        )  # fmt: skip
