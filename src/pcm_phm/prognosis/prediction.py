"""Long-term prediction: particles propagated without measurements to the time of event.

Orchard & Vachtsevanos 2009 and Acuña & Orchard 2018: the current particles are propagated with
their weights frozen.

- ``first_passage`` (default): each particle draws a quantile q_i ~ U(0, 1), i.e. a failure
  threshold from the hazard-zone pdf; its time of event is the first time hazard(x_i(t)) ≥ q_i
  (``threshold_met``), linearly interpolated in the hazard inside the step. A model's own
  ``first_passage`` (a compiled kernel of the same law) runs when no projections are saved.
- ``orchard``: Orchard's hazard-zone sum, p(ToF = t_k) ∝ Σ_i w_i f_H(x_i(t_k)) with f_H the
  hazard-zone density (``hazard_pdf``); the samples are the time grid weighted by p.

:func:`march` is the one propagation loop: steps in chunks (``propagate``, doubling from 32 up to
256 steps), only particles that can still fail (first passage) or still lie below the hazard
zone's end (Orchard) are propagated unless projections are saved.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from pcm_phm.errors import InputError
from pcm_phm.prognosis.rng import KernelRandom
from pcm_phm.prognosis.rul import RULDistribution, weighted_quantile_columns

if TYPE_CHECKING:
    from pcm_phm.prognosis.interface import DegradationModel

FloatArray = NDArray[np.float64]

PREDICTION_METHODS = ("first_passage", "orchard")


@dataclass(frozen=True)
class March:
    """Outcome of :func:`march`: ToE per particle (first passage) or Orchard's mass per step,
    and the saved projection quantiles."""

    time_of_event: FloatArray
    orchard_mass: FloatArray
    trajectory_times: FloatArray | None
    trajectory_quantiles: FloatArray | None


def march(
    model: DegradationModel,
    particles: FloatArray,
    weights: FloatArray,
    q: FloatArray | None,
    t0: float,
    dt: float,
    n_steps: int,
    rng: KernelRandom,
    save_every: int = 0,
    chunk_steps: int = 32,
    max_chunk_steps: int = 256,
) -> March:
    """Propagate ``particles`` from ``t0`` by ``n_steps`` steps of ``dt`` (module docstring).

    ``q`` are the threshold quantiles (first passage) or ``None`` (Orchard's sum); ``save_every``
    > 0 keeps the weighted 5/50/95 % state quantiles every that many steps.
    """
    x = np.array(particles, dtype=float, copy=True)
    n, n_states = x.shape
    w = np.asarray(weights, dtype=float)
    first = q is not None
    qa = np.asarray(q, dtype=float) if q is not None else np.ones(n)
    compress = save_every <= 0
    toe = np.full(n, np.inf)
    h0 = np.asarray(model.hazard(x), dtype=float)
    if first:  # already beyond its threshold: fails now
        toe[h0 >= qa] = t0
    live = np.flatnonzero(h0 < qa) if compress else np.arange(n)
    x, h_prev = x[live], h0[live]
    orchard = np.zeros(n_steps)
    save_t: list[float] = []
    save_q: list[FloatArray] = []
    qs = np.array([0.05, 0.5, 0.95])
    k, m = 0, chunk_steps
    while k < n_steps and live.size:
        m = min(m, n_steps - k)
        block = model.propagate(x, None, dt, m, rng)
        flat = block.reshape(m * live.size, n_states)
        h = np.asarray(model.hazard(flat), dtype=float).reshape(m, live.size)
        t_grid = t0 + dt * (k + 1 + np.arange(m))
        if first:
            hit = (h >= qa[live]) & np.isinf(toe[live])
            new = hit.any(axis=0)
            if new.any():
                j = hit.argmax(axis=0)[new]
                cols = np.flatnonzero(new)
                h_after = h[j, cols]
                h_before = np.where(j > 0, h[np.maximum(j - 1, 0), cols], h_prev[cols])
                dh = h_after - h_before
                frac = np.where(
                    dh > 0, (qa[live[cols]] - h_before) / np.where(dh > 0, dh, 1.0), 1.0
                )
                toe[live[cols]] = t_grid[j] - dt * (1.0 - np.clip(frac, 0.0, 1.0))
            keep = np.isinf(toe[live])
        else:
            pdf = np.asarray(model.hazard_pdf(flat), dtype=float).reshape(m, live.size)
            orchard[k : k + m] = pdf @ w[live]
            keep = h[-1] < 1.0
        if save_every > 0:
            js = [j for j in range(m) if (k + j + 1) % save_every == 0]
            if js:  # the saved steps of the chunk in one sort: (3, len(js), n_states)
                qv = weighted_quantile_columns(block[js].transpose(1, 0, 2), w, qs)
                save_t += [float(t_grid[j]) for j in js]
                save_q += [qv[:, i] for i in range(len(js))]
        x, h_prev = block[-1], h[-1]
        k += m
        m = min(2 * m, max_chunk_steps)
        if compress:
            live, x, h_prev = live[keep], x[keep], h_prev[keep]
        elif first and not np.isinf(toe).any():
            break
    traj_t = np.array(save_t) if save_every > 0 else None
    traj_q = np.stack(save_q, axis=1) if save_q else None
    return March(toe, orchard, traj_t, traj_q)


def predict_time_of_event(
    model: DegradationModel,
    particles: FloatArray,
    weights: FloatArray,
    t0: float,
    horizon: float,
    dt: float,
    rng: KernelRandom,
    method: str = "first_passage",
    save_every: int = 0,
) -> RULDistribution:
    """ToE distribution of ``particles`` (frozen ``weights``) from ``t0`` (module docstring).

    ``horizon`` and ``dt`` are in the model's time unit; particles still healthy at the horizon
    are censored (ToE = inf).
    """
    if method not in PREDICTION_METHODS:
        raise InputError("method", method, f"one of {list(PREDICTION_METHODS)}")
    if not (dt > 0 and horizon > 0):
        raise InputError("dt/horizon", (dt, horizon), "positive numbers")
    n_steps = int(np.ceil(horizon / dt))
    x = np.ascontiguousarray(particles, dtype=np.float64)
    w = np.asarray(weights, dtype=float)
    if method == "orchard":
        model.hazard_pdf(x[:1])  # a clear error before any work when the model has no density
    q = rng.random(x.shape[0]) if method == "first_passage" else None
    if q is not None and save_every <= 0:
        toe = np.asarray(model.first_passage(x, q, float(t0), float(dt), n_steps, rng), float)
        return RULDistribution(t0, toe, w, method)
    res = march(model, x, w, q, float(t0), float(dt), n_steps, rng, save_every=save_every)
    tt, tq = res.trajectory_times, res.trajectory_quantiles
    if q is not None:
        return RULDistribution(t0, res.time_of_event, w, method, tt, tq)
    if res.orchard_mass.sum() <= 0:
        return RULDistribution(t0, np.array([np.inf]), np.array([1.0]), method, tt, tq)
    grid = np.asarray(t0 + dt * np.arange(1, n_steps + 1), dtype=np.float64)
    return RULDistribution(t0, grid, res.orchard_mass, method, tt, tq)
