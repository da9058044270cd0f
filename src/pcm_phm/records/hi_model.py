"""Priors of the template health-indicator model learnt from recorded filter runs.

The model itself, :class:`~pcm_phm.prognosis.models.hi_template.HIDegradationModel` (a log-dP
health indicator following time-warped degradation templates), lives in :mod:`pcm_phm.prognosis`;
this module learns its templates and priors from the block means of recordings.

This matters for clogging filters: the filter's life is set by the deposited particle mass,
proportional to the filtrate volume times the suspension concentration (cake filtration,
dP ∝ α·c·V/A², Hermia 1982), so a run with a higher concentration runs the *same* curve on a
faster clock (on the PHME20 runs the product concentration × time to clogging is constant within
a few %). A slightly faster clock shows in the slow phase as a slightly higher, steeper dP curve
long before the knee; the level offset is therefore kept small (otherwise it absorbs that signal).

- Weak default (no training data, :func:`default_prior`): one linear template ``Y(u) = u`` (unit
  slope), so ``h = b + u`` grows at the rate r [1/time unit]: plain exponential growth of dP with
  a random-walk rate; b starts at the run's first level.
- Trained (:func:`fit_hi_prior`): each run-to-failure training run gives one template, its block
  means smoothed (moving average), in log, made non-decreasing by isotonic regression, on its own
  time from the start of the run (a new filter at u = 0), extended past its end with its final
  slope (:func:`template_from_run`). Then r is a dimensionless time-scale factor around 1 and b
  an offset around 0. Also learnt: the spread of the time scale (from the spread of the lives),
  the measurement noise (least squares of the squared residuals on
  ``sigma_a^2 + sigma_rel^2 dP^2``, inflated for model mismatch and for the correlation of the
  residuals), and the healthy baseline of the detector (early part of each run).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from pcm_phm.errors import InputError
from pcm_phm.prognosis.baselines import moving_average
from pcm_phm.prognosis.measurement import isotonic
from pcm_phm.prognosis.models.hi_template import HIPrior, Templates
from pcm_phm.records.blocks import Blocks, block_means

__all__ = [
    "Blocks",
    "HIPrior",
    "Templates",
    "block_means",
    "default_prior",
    "fit_hi_prior",
    "template_from_run",
]

FloatArray = NDArray[np.float64]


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
