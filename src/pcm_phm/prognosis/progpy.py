"""NASA ProgPy interoperability: run pcm-phm models in ProgPy, and ProgPy models in pcm-phm.

Needs the optional extra ``progpy`` (``pip install 'pcm-phm[progpy]'``, ProgPy 1.9); nothing else
in :mod:`pcm_phm` imports this module.

Export, :func:`to_progpy` → :class:`ExportedModel`
    Any :class:`~pcm_phm.prognosis.model.DegradationModel` becomes a vectorised ProgPy
    ``PrognosticsModel`` whose interface is data: ``states`` = the model's ``state_names`` plus
    ``threshold_quantile`` u, ``inputs`` = [] (the pcm-phm protocol has none), ``outputs`` =
    [``output``], ``events`` = [``event``]. Equations, with h the model's hazard (threshold CDF):

        next_state(x, dt) = [transition(x, dt, rng), u]    (u constant; dt ≤ 0 returns x)
        output(x)         = mean of measurement_moments(x)   (predicted measurement)
        event_state(x)    = event_state(x)                   (1 healthy → 0 failed)
        threshold_met(x)  = h(x) ≥ u

    A particle carrying u ~ U(0, 1) fails when h(x) ≥ u, i.e. when its degradation reaches the
    threshold θ = F_H⁻¹(u) drawn from the hazard zone — the same event as pcm-phm's first passage
    (:mod:`pcm_phm.prognosis.filter`), so ProgPy's ``simulate_to_threshold`` and ``MonteCarlo``
    predictor give the same ToE law (ProgPy reports the end of the step in which the threshold is
    met; pcm-phm interpolates inside it). Process noise is inside ``transition`` (ProgPy's own
    ``process_noise`` stays 0); ProgPy's estimators use a constant Gaussian measurement noise
    (``measurement_noise_std``, by default the median predicted spread over the prior), an
    approximation when the model's spread depends on the state. Every draw comes from the
    exported model's Generator (``seed``); ProgPy's global-state noise functions are replaced by
    seeded ones (:func:`seed_progpy_noise`).

    ProgPy's ``ParticleFilter`` and ``MonteCarlo`` run the exported model. Its
    ``UnscentedKalmanFilter`` needs a noise-free ``next_state``: export a copy of the model with
    its process-noise stds set to 0 (e.g. ``OcclusionModel.replace(growth_noise_std=0, ...)``) and
    give the UKF its process noise (``Q``); the protocol itself has no noise-free transition. The
    export holds Python objects (the model, its Generator): ProgPy's ``to_json`` cannot rebuild it.

Wrap, :class:`ProgPyDegradationModel`
    A ProgPy ``PrognosticsModel`` seen as a pcm-phm ``DegradationModel``, so that
    :class:`~pcm_phm.prognosis.filter.ParticleFilter` runs it. With the ProgPy model's laws
    (constant inputs u, its ``next_state``, ``output``, ``event_state``, ``threshold_met``):

        initial    x_i = x0 + s·ε_i,  ε_i ~ N(0, I)                 (s: ``initial_std``)
        transition x' = limits(next_state(x, u, dt)) + dt·σ_w·η,  η ~ N(0, I)
        likelihood log p(z | x) = Σ_k log N(z_k; output_k(x), σ_v,k²)
        event_state(x) = event_state(x)[event],  hazard(x) = 1[threshold_met(x)[event]]

    The process-noise term dt·σ_w·η is ProgPy's own (``apply_process_noise``, "normal"), so both
    filters run the same model; σ_w and σ_v default to the ProgPy model's ``process_noise`` and
    ``measurement_noise`` parameters.

Reproducible ProgPy runs
    ProgPy draws from NumPy's global generator (noise functions, filterpy's resamplers).
    :func:`seed_progpy_noise` binds its Gaussian process and measurement noise to a given
    Generator (same law); :func:`progpy_resampler` gives ProgPy's ``ParticleFilter`` one of
    pcm-phm's resampling schemes driven by a Generator.

References: C. Teubert, M. Daigle et al., ProgPy 1.9 documentation (PrognosticsModel,
ParticleFilter, MonteCarlo); Arulampalam et al., IEEE TSP 50(2), 2002.
"""

from __future__ import annotations

import types
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

try:
    from progpy import PrognosticsModel
    from progpy.uncertain_data import UnweightedSamples
except ImportError as exc:  # pragma: no cover - exercised by a subprocess test
    raise ImportError(
        "pcm_phm.prognosis.progpy needs NASA ProgPy (progpy==1.9.0): pip install 'pcm-phm[progpy]'"
    ) from exc

from pcm_phm.errors import InputError
from pcm_phm.prognosis.model import DegradationModel
from pcm_phm.prognosis.resampling import get_resampler

FloatArray = NDArray[np.float64]

THRESHOLD_STATE = "threshold_quantile"

__all__ = [
    "THRESHOLD_STATE",
    "ExportedModel",
    "MeasuredModel",
    "ProgPyDegradationModel",
    "progpy_resampler",
    "seed_progpy_noise",
    "to_progpy",
]


@runtime_checkable
class MeasuredModel(DegradationModel, Protocol):
    """A degradation model that also predicts its measurement (needed for ProgPy's ``output``)."""

    def measurement_moments(self, x: FloatArray, z: Any) -> tuple[FloatArray, FloatArray]:
        """Predicted measurement mean and spread of each particle [measurement unit]."""
        ...


# --------------------------------------------------------------------------------------------
# seeded ProgPy noise and resampling
# --------------------------------------------------------------------------------------------
def seed_progpy_noise(model: Any, rng: np.random.Generator) -> Any:
    """Make ``model``'s Gaussian process and measurement noise draw from ``rng``; returns it.

    Same law as ProgPy's "normal" noise functions (x += dt·N(0, σ_w), z += N(0, σ_v)), with
    σ from the model's ``process_noise`` / ``measurement_noise`` parameters. Setting one of those
    parameters again makes ProgPy rebind its own (global-state) function: call this again.
    """
    if not isinstance(model, PrognosticsModel):
        raise InputError("model", type(model).__name__, "a progpy PrognosticsModel")
    for key in ("process_noise", "measurement_noise"):
        dist = str(model.parameters.get(f"{key}_dist", "normal")).lower()
        if callable(model.parameters[key]) or dist not in ("normal", "gaussian"):
            raise InputError(f"{key}_dist", dist, "'normal' noise given as numbers (std)")

    def process_noise(self: Any, x: Any, dt: float = 1.0) -> Any:
        sd = self.parameters["process_noise"].matrix
        x.matrix = x.matrix + dt * rng.normal(0.0, 1.0, size=x.matrix.shape) * sd
        return x

    def measurement_noise(self: Any, z: Any) -> Any:
        sd = self.parameters["measurement_noise"].matrix
        z.matrix = z.matrix + rng.normal(0.0, 1.0, size=z.matrix.shape) * sd
        return z

    model.apply_process_noise = types.MethodType(process_noise, model)
    model.apply_measurement_noise = types.MethodType(measurement_noise, model)
    return model


def progpy_resampler(
    rng: np.random.Generator, scheme: str = "systematic"
) -> Callable[[Any], NDArray[np.intp]]:
    """A ``resample_fcn`` for ProgPy's ``ParticleFilter``: pcm-phm's ``scheme`` driven by ``rng``.

    >>> f = progpy_resampler(np.random.default_rng(0))
    >>> f(np.array([0.0, 1.0, 0.0])).tolist()
    [1, 1, 1]
    """
    resample = get_resampler(scheme)

    def resample_fcn(weights: Any) -> NDArray[np.intp]:
        w = np.asarray(weights, dtype=np.float64)
        return resample(w / w.sum(), rng)

    return resample_fcn


# --------------------------------------------------------------------------------------------
# export: a pcm-phm model as a ProgPy PrognosticsModel
# --------------------------------------------------------------------------------------------
class ExportedModel(PrognosticsModel):  # type: ignore[misc]
    """A pcm-phm :class:`DegradationModel` as a vectorised ProgPy ``PrognosticsModel``.

    Build it with :func:`to_progpy` (module docstring for the equations). Times are in the
    degradation model's time unit (flight hours for :class:`~pcm_phm.prognosis.OcclusionModel`).

    Attributes
    ----------
    degradation_model : DegradationModel
        The exported model.
    rng : numpy.random.Generator
        Source of every draw of ``next_state`` and of the measurement noise.
    """

    is_vectorized = True

    def __init__(
        self,
        model: DegradationModel,
        seed: int | np.random.SeedSequence = 0,
        event: str = "failure",
        output: str = "z",
        measurement_noise_std: float | None = None,
        n_prior: int = 4096,
    ) -> None:
        if not isinstance(model, DegradationModel):
            raise InputError("model", type(model).__name__, "a pcm-phm DegradationModel")
        if THRESHOLD_STATE in model.state_names:
            raise InputError("model.state_names", model.state_names, f"no '{THRESHOLD_STATE}'")
        self.degradation_model = model
        self._measured = isinstance(model, MeasuredModel)
        self._k = int(model.n_states)
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        prior_ss, run_ss = ss.spawn(2)
        self.rng = np.random.default_rng(run_ss)
        prior = np.asarray(model.initial(int(n_prior), np.random.default_rng(prior_ss)), float)
        if measurement_noise_std is None:
            measurement_noise_std = (
                float(np.median(self._moments(prior)[1])) if self._measured else 0.0
            )
        if not measurement_noise_std >= 0:
            raise InputError("measurement_noise_std", measurement_noise_std, "a std >= 0")
        # the interface, as data (instance attributes: ProgPy reads them in __init__)
        self.states = [*model.state_names, THRESHOLD_STATE]
        self.inputs: list[str] = []
        self.outputs = [output] if self._measured else []
        self.events = [event]
        x0 = {name: float(v) for name, v in zip(model.state_names, prior.mean(axis=0), strict=True)}
        x0[THRESHOLD_STATE] = 0.5
        super().__init__(
            x0=x0,
            process_noise=0.0,
            measurement_noise={output: float(measurement_noise_std)} if self._measured else {},
        )
        seed_progpy_noise(self, self.rng)

    # --- conversions between ProgPy containers (n_states, n) and pcm-phm arrays (n, n_states) ---
    def _array(self, x: Any) -> FloatArray:
        rows = [np.atleast_1d(np.asarray(x[name], dtype=np.float64)) for name in self.states]
        return np.ascontiguousarray(np.stack(rows, axis=1))

    def _moments(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        assert isinstance(self.degradation_model, MeasuredModel)
        mean, sd = self.degradation_model.measurement_moments(x, 0.0)
        return np.asarray(mean, dtype=float), np.asarray(sd, dtype=float)

    @staticmethod
    def _scalar_if_one(v: Any) -> Any:
        a = np.asarray(v)
        return a.reshape(-1)[0].item() if a.size == 1 else a

    # --- ProgPy equations ------------------------------------------------------------------
    def initialize(self, u: Any = None, z: Any = None) -> Any:
        """The prior mean (u = 0.5); use :meth:`sample_initial` for the prior itself."""
        return self.StateContainer(self.parameters["x0"])

    def sample_initial(self, n: int) -> Any:
        """``n`` particles from the model's prior, each with its u ~ U(0, 1) (UnweightedSamples)."""
        x = np.asarray(self.degradation_model.initial(int(n), self.rng), dtype=float)
        return self.samples(x)

    def samples(self, particles: FloatArray, quantiles: FloatArray | None = None) -> Any:
        """pcm-phm particles (n, n_states) as ProgPy ``UnweightedSamples``.

        ``quantiles`` are the threshold quantiles u (n,); drawn U(0, 1) from :attr:`rng` if omitted.
        """
        x = np.asarray(particles, dtype=float)
        if x.ndim != 2 or x.shape[1] != self._k:
            raise InputError("particles", x.shape, f"an array of shape (n, {self._k})")
        u = np.asarray(self.rng.random(x.shape[0]) if quantiles is None else quantiles, float)
        if u.shape != (x.shape[0],) or np.any((u < 0) | (u > 1)):
            raise InputError("quantiles", u.shape, f"{x.shape[0]} numbers in [0, 1]")
        matrix = np.vstack([x.T, u[None, :]])
        return UnweightedSamples(
            [self.StateContainer(matrix[:, i : i + 1].copy()) for i in range(x.shape[0])],
            _type=self.StateContainer,
        )

    def next_state(self, x: Any, u: Any, dt: float) -> Any:
        """One pcm-phm ``transition`` over ``dt``; u unchanged. ``dt ≤ 0`` (ProgPy's container
        probe in ``simulate_to_threshold``) returns the state unchanged and draws nothing."""
        if not dt > 0:
            return self.StateContainer(np.array(x.matrix, dtype=np.float64, copy=True))
        a = self._array(x)
        a[:, : self._k] = self.degradation_model.transition(a[:, : self._k], float(dt), self.rng)
        return self.StateContainer(np.ascontiguousarray(a.T))

    def output(self, x: Any) -> Any:
        """Predicted measurement (mean of ``measurement_moments``) of each state."""
        if not self._measured:
            return self.OutputContainer({})
        mean = self._moments(self._array(x)[:, : self._k])[0]
        return self.OutputContainer(np.atleast_2d(mean))

    def event_state(self, x: Any) -> dict[str, Any]:
        """The model's event state, 1 healthy → 0 failed."""
        es = self.degradation_model.event_state(self._array(x)[:, : self._k])
        return {self.events[0]: self._scalar_if_one(es)}

    def threshold_met(self, x: Any) -> dict[str, Any]:
        """Failed when the hazard (threshold CDF) at the state reaches the particle's quantile u."""
        a = self._array(x)
        met = np.asarray(self.degradation_model.hazard(a[:, : self._k])) >= a[:, self._k]
        return {self.events[0]: self._scalar_if_one(met)}


def to_progpy(
    model: DegradationModel,
    seed: int | np.random.SeedSequence = 0,
    event: str = "failure",
    output: str = "z",
    measurement_noise_std: float | None = None,
) -> ExportedModel:
    """Export a pcm-phm degradation model as a ProgPy ``PrognosticsModel``.

    Parameters
    ----------
    model : DegradationModel
        Any pcm-phm model (e.g. :class:`~pcm_phm.prognosis.OcclusionModel`). With
        ``measurement_moments`` it has an output; without, ProgPy can only predict with it.
    seed : int or numpy SeedSequence
        Seed of every random draw (the prior used for ``x0`` and the noise, and the dynamics).
    event : str
        Name of the ProgPy event (failure of the model).
    output : str
        Name of the ProgPy output (the model's measurement).
    measurement_noise_std : float or None
        Constant measurement-noise std for ProgPy's estimators [measurement unit]; ``None``:
        the median predicted spread over 4096 prior particles.

    Returns
    -------
    ExportedModel
        A vectorised ``PrognosticsModel``; ``sample_initial(n)`` or ``samples(particles)`` give
        the ``UnweightedSamples`` that ProgPy's estimators and predictors start from.
    """
    return ExportedModel(
        model, seed=seed, event=event, output=output, measurement_noise_std=measurement_noise_std
    )


# --------------------------------------------------------------------------------------------
# wrap: a ProgPy PrognosticsModel as a pcm-phm DegradationModel
# --------------------------------------------------------------------------------------------
def _per_key(value: Any, keys: Sequence[str], name: str) -> FloatArray:
    """A std given as a number, a mapping key → number or a ProgPy container, as an array."""
    if isinstance(value, int | float | np.floating | np.integer):
        out = np.full(len(keys), float(value))
    elif isinstance(value, Mapping) or hasattr(value, "keys"):
        missing = [k for k in value.keys() if k not in keys]
        if missing:
            raise InputError(name, missing, f"keys among {list(keys)}")
        out = np.array([float(np.asarray(value[k]).reshape(-1)[0]) if k in value else 0.0
                        for k in keys])  # fmt: skip
    else:
        raise InputError(name, type(value).__name__, f"a number or a mapping over {list(keys)}")
    if not (np.isfinite(out).all() and np.all(out >= 0)):
        raise InputError(name, out.tolist(), "finite stds >= 0")
    return out


class ProgPyDegradationModel:
    """A ProgPy ``PrognosticsModel`` as a pcm-phm :class:`DegradationModel` (module docstring).

    Parameters
    ----------
    model : progpy.PrognosticsModel
        The ProgPy model (vectorised models run all particles in one call).
    initial_std : float or mapping state → float
        Spread s of the Gaussian prior around ``x0`` [state units].
    x0 : mapping state → float, optional
        Prior mean; default ``model.initialize(inputs)``.
    inputs : mapping input → float, optional
        Constant inputs u [input units] (default: none; every model input must be given).
    process_noise_std : float or mapping state → float, optional
        σ_w of the additive noise dt·σ_w·η [state units per time unit]; default the model's
        ``process_noise`` parameter.
    measurement_noise_std : float or mapping output → float, optional
        σ_v of each output [output units]; default the model's ``measurement_noise`` parameter.
    event : str, optional
        The event whose ``event_state`` and ``threshold_met`` the filter uses; default the model's
        first event.
    """

    def __init__(
        self,
        model: Any,
        initial_std: float | Mapping[str, float],
        x0: Mapping[str, float] | None = None,
        inputs: Mapping[str, float] | None = None,
        process_noise_std: float | Mapping[str, float] | None = None,
        measurement_noise_std: float | Mapping[str, float] | None = None,
        event: str | None = None,
    ) -> None:
        if not isinstance(model, PrognosticsModel):
            raise InputError("model", type(model).__name__, "a progpy PrognosticsModel")
        self.progpy_model = model
        self.state_names: tuple[str, ...] = tuple(model.states)
        self.output_names: tuple[str, ...] = tuple(model.outputs)
        self.n_states = len(self.state_names)
        given = dict(inputs or {})
        if set(given) != set(model.inputs):
            raise InputError("inputs", sorted(given), f"a value for each of {list(model.inputs)}")
        self.inputs = model.InputContainer({k: float(v) for k, v in given.items()})
        events = list(model.events)
        if not events:
            raise InputError("model", type(model).__name__, "a ProgPy model with events")
        self.event = events[0] if event is None else event
        if self.event not in events:
            raise InputError("event", self.event, f"one of {events}")
        start = model.initialize(self.inputs) if x0 is None else x0
        self.x0 = np.array([float(np.asarray(start[k]).reshape(-1)[0]) for k in self.state_names])
        self.initial_std = _per_key(initial_std, self.state_names, "initial_std")
        pn = model.parameters["process_noise"] if process_noise_std is None else process_noise_std
        if callable(pn):
            raise InputError("process_noise_std", "a function", "stds per state (numbers)")
        self.process_noise_std = _per_key(pn, self.state_names, "process_noise_std")
        mn = (
            model.parameters["measurement_noise"]
            if measurement_noise_std is None
            else measurement_noise_std
        )
        if callable(mn):
            raise InputError("measurement_noise_std", "a function", "stds per output (numbers)")
        self.measurement_noise_std = _per_key(mn, self.output_names, "measurement_noise_std")
        limits = dict(model.state_limits)
        self._limits: tuple[FloatArray, FloatArray] | None = None
        if limits:
            lo = np.array([float(limits.get(k, (-np.inf, np.inf))[0]) for k in self.state_names])
            hi = np.array([float(limits.get(k, (-np.inf, np.inf))[1]) for k in self.state_names])
            self._limits = (lo, hi)

    # --- containers --------------------------------------------------------------------------
    def _container(self, x: FloatArray) -> Any:
        return self.progpy_model.StateContainer(np.ascontiguousarray(np.asarray(x, float).T))

    def _rows(self, data: Any, keys: Sequence[str], n: int) -> FloatArray:
        cols = [np.broadcast_to(np.asarray(data[k], dtype=float).reshape(-1), (n,)) for k in keys]
        return np.stack(cols, axis=1)

    def _each(self, fn: Callable[[Any], Any], x: FloatArray, keys: Sequence[str]) -> FloatArray:
        """``fn`` over all particles: one call when the model is vectorised, else one each."""
        if self.progpy_model.is_vectorized:
            return self._rows(fn(self._container(x)), keys, x.shape[0])
        return np.vstack([self._rows(fn(self._container(xi[None, :])), keys, 1) for xi in x])

    # --- DegradationModel ----------------------------------------------------------------------
    def initial(self, n: int, rng: np.random.Generator) -> FloatArray:
        """Prior particles x0 + s·ε, shape (n, n_states)."""
        return self.x0 + self.initial_std * rng.standard_normal((int(n), self.n_states))

    def transition(self, x: FloatArray, dt: float, rng: np.random.Generator) -> FloatArray:
        """ProgPy ``next_state`` over ``dt``, plus dt·σ_w·η, then the state limits (ProgPy's
        order: ``apply_limits(apply_process_noise(next_state(x)))``, clipped without warnings)."""
        m = self.progpy_model
        u = self.inputs

        def step(xc: Any) -> Any:
            return m.next_state(xc, u, float(dt))

        nxt = self._each(step, np.asarray(x, dtype=float), self.state_names)
        nxt = nxt + float(dt) * self.process_noise_std * rng.standard_normal(nxt.shape)
        if self._limits is not None:
            nxt = np.clip(nxt, self._limits[0], self._limits[1])
        return nxt

    def predicted_output(self, x: FloatArray) -> FloatArray:
        """ProgPy ``output`` of each particle, shape (n, n_outputs) [output units]."""
        return self._each(self.progpy_model.output, np.asarray(x, float), self.output_names)

    def log_likelihood(self, x: FloatArray, z: Any) -> FloatArray:
        """Σ over the outputs of log N(z_k; output_k(x), σ_v,k²); ``z`` a mapping or a sequence
        in ``model.outputs`` order; NaN entries are ignored."""
        if isinstance(z, Mapping) or hasattr(z, "keys"):
            za = np.array([float(z[k]) if k in z else np.nan for k in self.output_names])
        else:
            za = np.atleast_1d(np.asarray(z, dtype=float)).reshape(-1)
        if za.size != len(self.output_names):
            raise InputError("z", za.size, f"{len(self.output_names)} outputs {self.output_names}")
        use = np.isfinite(za)
        sd = self.measurement_noise_std
        if np.any(sd[use] <= 0):
            raise InputError("measurement_noise_std", sd.tolist(), "positive stds of the outputs")
        zp = self.predicted_output(x)[:, use]
        r = (za[use] - zp) / sd[use]
        return np.asarray(
            np.sum(-0.5 * r * r - np.log(sd[use]) - 0.5 * np.log(2 * np.pi), axis=1),
            dtype=np.float64,
        )

    def event_state(self, x: FloatArray) -> FloatArray:
        """ProgPy ``event_state`` of :attr:`event` of each particle [-]."""
        return self._each(self.progpy_model.event_state, np.asarray(x, float), [self.event])[:, 0]

    def hazard(self, x: FloatArray) -> FloatArray:
        """1 where ProgPy's ``threshold_met`` of :attr:`event` holds, else 0 (a sharp threshold)."""
        met = self._each(self.progpy_model.threshold_met, np.asarray(x, float), [self.event])
        return met[:, 0].astype(np.float64)
