"""The model interface of the prognosis: a declared, generic degradation state-space model.

Everything the filter (:mod:`.filter`) and the predictor (:mod:`.prediction`) use is a member of
:class:`DegradationModel`, so the type checker sees it; nothing is looked up by name. The model's
interface is data, as in NASA ProgPy's ``PrognosticsModel`` — ``states``, ``inputs``, ``outputs``,
``events`` (tuples of names) — and its equations are methods, vectorised over particles
(x has shape (n, len(states))):

    x₀ ~ p(x₀)                       initial(n, rng)
    x_k = f(x_{k−1}, u_k, dt, w_k)   next_state(x, u, dt, rng)    (process noise w from rng)
    ẑ_k, s_k = h(x_k, u_k)           output(x, u, n_records)      (predicted measurement, spread)
    log p(z_k | x_k, u_k)            log_likelihood(x, z, u)
    event_state(x) ∈ [0, 1]          1 healthy → 0 failed
    hazard(x) = P(θ ≤ x)             failure-threshold CDF at the state
    threshold_met(x, q)              hazard(x) ≥ q

Operating conditions enter as inputs u (a mapping input name → values of the records of one
time), never by pre-adjusting the measurements. A particle that carries a quantile q ~ U(0, 1)
fails when hazard(x) ≥ q, the same event as drawing its threshold θ = F⁻¹(q) from the hazard-zone
pdf and testing the degradation against it; this is how first-passage prediction stays generic.

Built on ``next_state``, with defaults every model inherits and a compiled model may replace by
one kernel of the same law (tests check the equality):

- ``propagate(x, u, dt, n_steps, rng)``: ``n_steps`` transitions, shape (n_steps, n, n_states);
- ``first_passage(x, q, t0, dt, n_steps, rng)``: time of event of each particle, the first time
  ``threshold_met`` holds (linearly interpolated in the hazard inside the step, ``inf`` when not
  reached) — :func:`pcm_phm.prognosis.prediction.march`;
- ``filter_step(x, log_w, z, u, dt, scheme, ess_frac, rng)``: one SIR step, transition over dt
  (none for dt = 0), likelihood, log-weight normalisation, resampling with the compiled scheme
  ``scheme`` when ESS < ess_frac·n (always for ess_frac ≤ 0).

Every draw comes from one :class:`~pcm_phm.prognosis.rng.KernelRandom`, so a fused compiled
``filter_step`` and the generic one give the same draws for the same seed.

References: C. Teubert, M. Daigle et al., ProgPy documentation (PrognosticsModel: states, inputs,
outputs, events, next_state, output, event_state, threshold_met); N. Chopin, O. Papaspiliopoulos,
"An Introduction to Sequential Monte Carlo", Springer 2020 (state-space models as objects);
Arulampalam et al., "A tutorial on particle filters", IEEE TSP 50(2), 2002.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from pcm_phm.errors import InputError
from pcm_phm.prognosis.prediction import march
from pcm_phm.prognosis.resampling import normalise_log_weights, resample_if_needed
from pcm_phm.prognosis.rng import KernelRandom

FloatArray = NDArray[np.float64]
Inputs = Mapping[str, Any] | None
"""Inputs of one time: input name → value(s) of the records of that time, or ``None``."""


class StepResult(NamedTuple):
    """One SIR step: particles, normalised log-weights, log evidence, ESS, whether resampled."""

    particles: FloatArray
    log_weights: FloatArray
    log_evidence: float
    ess: float
    resampled: bool


class DegradationModel(ABC):
    """A degradation process as the filter and the predictor see it (module docstring).

    Subclasses give ``states`` and the six equations; ``inputs`` (default none), ``outputs``
    (default ``("z",)``) and ``events`` (default ``("failure",)``) may be overridden.
    """

    # --- the interface as data ------------------------------------------------------------------
    @property
    @abstractmethod
    def states(self) -> tuple[str, ...]:
        """Names of the state components."""

    @property
    def inputs(self) -> tuple[str, ...]:
        """Names of the inputs (operating conditions) the model reads; none by default."""
        return ()

    @property
    def outputs(self) -> tuple[str, ...]:
        """Names of the measured outputs."""
        return ("z",)

    @property
    def events(self) -> tuple[str, ...]:
        """Names of the events (the failure the RUL is predicted for)."""
        return ("failure",)

    @property
    def n_states(self) -> int:
        """Length of the state vector."""
        return len(self.states)

    @property
    def state_names(self) -> tuple[str, ...]:
        """Same as :attr:`states`."""
        return self.states

    # --- equations ------------------------------------------------------------------------------
    @abstractmethod
    def initial(self, n: int, rng: KernelRandom) -> FloatArray:
        """``n`` particles from the prior, shape (n, n_states)."""

    @abstractmethod
    def next_state(self, x: FloatArray, u: Inputs, dt: float, rng: KernelRandom) -> FloatArray:
        """Particles ``x`` propagated over ``dt`` [model time unit] (a new array)."""

    @abstractmethod
    def output(self, x: FloatArray, u: Inputs = None, n_records: int = 1) -> tuple[Any, Any]:
        """Predicted measurement mean and spread of each particle for the mean of ``n_records``
        records taken at inputs ``u`` [output unit], shapes (n,) (or (n, n_outputs))."""

    @abstractmethod
    def log_likelihood(self, x: FloatArray, z: Any, u: Inputs = None) -> FloatArray:
        """log p(z | x_i, u) of each particle, shape (n,); ``z`` a value or the records of one time."""

    @abstractmethod
    def event_state(self, x: FloatArray) -> FloatArray:
        """Health of each particle in [0, 1]: 1 healthy, 0 failed."""

    @abstractmethod
    def hazard(self, x: FloatArray) -> FloatArray:
        """Probability that each particle has failed (threshold CDF at its state), in [0, 1]."""

    def threshold_met(self, x: FloatArray, q: FloatArray) -> NDArray[np.bool_]:
        """Whether each particle with threshold quantile ``q`` has failed: hazard(x) ≥ q."""
        return np.asarray(self.hazard(x) >= q)

    def hazard_pdf(self, x: FloatArray) -> FloatArray:
        """Hazard-zone density at each particle's state (Orchard's sum); not every model has one."""
        raise InputError("method", "orchard", "'first_passage' (this model has no hazard density)")

    def degradation(self, x: FloatArray) -> FloatArray:
        """The degradation variable of each particle (by default the first state)."""
        return np.asarray(x[:, 0], dtype=np.float64)

    # --- built on next_state ----------------------------------------------------------------------
    def propagate(
        self, x: FloatArray, u: Inputs, dt: float, n_steps: int, rng: KernelRandom
    ) -> FloatArray:
        """``n_steps`` transitions, shape (n_steps, n, n_states) (repeated ``next_state``)."""
        out = np.empty((int(n_steps), *np.shape(x)))
        xs = x
        for k in range(int(n_steps)):
            xs = self.next_state(xs, u, dt, rng)
            out[k] = xs
        return out

    def first_passage(
        self, x: FloatArray, q: FloatArray, t0: float, dt: float, n_steps: int, rng: KernelRandom
    ) -> FloatArray:
        """Time of event of each particle for the threshold quantiles ``q`` (module docstring)."""
        w = np.full(np.shape(x)[0], 1.0 / max(np.shape(x)[0], 1))
        return march(self, x, w, q, t0, dt, int(n_steps), rng).time_of_event

    def filter_step(
        self,
        x: FloatArray,
        log_w: FloatArray,
        z: Any,
        u: Inputs,
        dt: float,
        scheme: int,
        ess_frac: float,
        rng: KernelRandom,
    ) -> StepResult:
        """One SIR step (module docstring); ``log_w`` normalised log-weights."""
        xk = self.next_state(x, u, dt, rng) if dt > 0 else x
        ll = np.ascontiguousarray(self.log_likelihood(xk, z, u), dtype=np.float64)
        a, w, lse, ess = normalise_log_weights(np.ascontiguousarray(log_w, np.float64), ll)
        if not math.isfinite(lse):
            return StepResult(xk, a, lse, ess, False)
        xr, res = resample_if_needed(
            np.ascontiguousarray(xk, dtype=np.float64), a, w, ess, scheme, ess_frac, rng.state
        )
        return StepResult(xr, a, float(lse), float(ess), bool(res))
