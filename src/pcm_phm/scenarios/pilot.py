"""Pilot and gust-stabilisation command sequences for mission phases.

The actuators' demanded motion is the sum, on each control axis (collective, longitudinal and
lateral cyclic, pedal), of

- the phase's **trim**, re-trimmed at each phase boundary by a raised-cosine ramp (position and
  speed continuous);
- the **pilot's inputs**: white noise through a second-order Butterworth low-pass whose natural
  frequency is the phase's pilot bandwidth (the half-power frequency of the position PSD), scaled
  so that the input's RMS speed is the condition's; for x'' + 2ζω x' + ω² x = b n with unit
  white noise n, var(x') = b²/(4ζω) (e.g. Papoulis, "Probability, random variables and
  stochastic processes", ch. 10), hence b = σ_v √(4ζω);
- the **stabilisation activity** turbulence demands: Dryden gusts (MIL-F-8785C, low-altitude
  model) through the pilot-plus-AFCS disturbance-rejection loop (second order, the model's
  stabilisation bandwidth), times the axis' gust gain [m/(m/s)].

Dryden forms (MIL-F-8785C; MIL-HDBK-1797), frozen turbulence convected at speed V, τ = L/V,
one-sided PSDs in frequency f [Hz] normalised so that their integral is σ²:

    G_u(f) = σ_u² 4τ_u / (1 + (2πfτ_u)²)
    G_w(f) = σ_w² 2τ_w (1 + 3(2πfτ_w)²) / (1 + (2πfτ_w)²)²     (v likewise, with τ_v)

realised by H_u(s) = σ_u √(2τ_u) / (1 + τ_u s) and H_w(s) = σ_w √τ_w (1 + √3 τ_w s) / (1 + τ_w s)²
driven by unit white noise; H_w is built as a cascade of two lags whose output matrix does not
depend on σ or τ, so the gust stays continuous when a phase changes them. Low-altitude scales
(h in ft, 10 <= h <= 1000): L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2;
σ_w = 0.1 W20, σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4 (W20: wind at 20 ft; light
turbulence 15 kt). Above 1000 ft the 1000-ft values are kept (estimate: MIL-F-8785C blends to its
medium/high-altitude model between 1000 and 2000 ft).

Discretisation is exact for the stochastic system (Van Loan, IEEE Trans. Automatic Control 23,
1978): x[k+1] = Φ x[k] + w[k], Φ = e^{A dt}, w ~ N(0, Q_d), Q_d = ∫_0^dt e^{Aτ} B Bᵀ e^{Aᵀτ} dτ,
so the sampled sequence has exactly the continuous process' covariance at the samples (its
PSD is the aliased continuous one). The first state is drawn from the stationary covariance, so
a sequence is stationary from its first sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from pcm_phm.scenarios.conditions import ACTUATORS, Condition, default_conditions
from pcm_phm.scenarios.missions import FlightPhase, Mission, ModelParams, Phase
from pcm_phm.scenarios.plots import plot_mission

FT_M = 0.3048  # one foot [m]
GUSTS = ("u", "v", "w")
N_STATES = 5 + 8 + 8  # gusts (u 1, v 2, w 2), pilot (4 axes x 2), stabilisation (4 axes x 2)
N_NOISES = 3 + 4  # gust u, v, w and one per pilot axis
_PILOT0, _STAB0 = 5, 13
_SQRT3 = math.sqrt(3.0)


# --------------------------------------------------------------------- Dryden (MIL-F-8785C)
def dryden_low_altitude(
    altitude_m: float, w20_m_s: float
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Scale lengths (L_u, L_v, L_w) [m] and intensities (σ_u, σ_v, σ_w) [m/s] of the
    MIL-F-8785C low-altitude Dryden model at height ``altitude_m`` [m] above ground, for the
    wind ``w20_m_s`` [m/s] at 20 ft; the height is held in [10, 1000] ft."""
    h_ft = min(max(altitude_m / FT_M, 10.0), 1000.0)
    d = 0.177 + 0.000823 * h_ft
    l_uv = h_ft / d**1.2 * FT_M
    s_w = 0.1 * w20_m_s
    s_uv = s_w / d**0.4
    return (l_uv, l_uv, h_ft * FT_M), (s_uv, s_uv, s_w)


def dryden_psd(
    f_hz: NDArray[np.float64] | float,
    component: str,
    sigma_m_s: float,
    scale_m: float,
    speed_m_s: float,
) -> NDArray[np.float64]:
    """One-sided Dryden PSD [(m/s)²/Hz] of gust ``component`` ('u', 'v' or 'w') at ``f_hz``
    [Hz]; its integral over [0, inf) is ``sigma_m_s``² [(m/s)²]."""
    tau = scale_m / speed_m_s
    x2 = (2.0 * np.pi * np.asarray(f_hz, dtype=float) * tau) ** 2
    if component == "u":
        return np.asarray(sigma_m_s**2 * 4.0 * tau / (1.0 + x2))
    return np.asarray(sigma_m_s**2 * 2.0 * tau * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2)


def dryden_state_space(
    component: str, sigma_m_s: float, scale_m: float, speed_m_s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(A, B, C) of the Dryden shaping filter of ``component`` driven by unit white noise;
    output y = C x [m/s]; C does not depend on σ or L/V."""
    tau = scale_m / speed_m_s
    if component == "u":
        a = np.array([[-1.0 / tau]])
        b = np.array([[sigma_m_s * math.sqrt(2.0 * tau) / tau]])
        return a, b, np.array([[1.0]])
    a = np.array([[-1.0 / tau, 0.0], [1.0 / tau, -1.0 / tau]])
    b = np.array([[sigma_m_s * math.sqrt(tau) / tau], [0.0]])
    return a, b, np.array([[_SQRT3, 1.0 - _SQRT3]])


# ------------------------------------------------------------------- discrete-time machinery
def discretise(
    a: NDArray[np.float64], b: NDArray[np.float64], dt_s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact sampling of dx = A x dt + B dW at step ``dt_s`` [s] (Van Loan 1978): (Φ, Q_d)."""
    # lazy: scipy.linalg (about 0.3 s) only on the mission path (simulation imports this module)
    from scipy.linalg import expm

    n = a.shape[0]
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = -a
    m[:n, n:] = b @ b.T
    m[n:, n:] = a.T
    e = expm(m * dt_s)
    phi = e[n:, n:].T
    q = phi @ e[:n, n:]
    return phi, 0.5 * (q + q.T)


def _sqrt_psd(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """L with L Lᵀ = q for a symmetric positive semi-definite q."""
    w, v = np.linalg.eigh(q)
    return np.asarray(v * np.sqrt(np.clip(w, 0.0, None)))


def stationary_covariance(phi: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
    """P = Φ P Φᵀ + Q_d: the stationary state covariance of the sampled system."""
    # lazy: scipy.linalg (about 0.3 s) only on the mission path
    from scipy.linalg import solve_discrete_lyapunov

    p = solve_discrete_lyapunov(phi, q)
    return np.asarray(0.5 * (p + p.T))


def run_lti(
    phi: NDArray[np.float64],
    q: NDArray[np.float64],
    n: int,
    rng: np.random.Generator,
    x0: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """``n`` states (n, n_x) of x[k+1] = Φ x[k] + w[k], w ~ N(0, Q_d); x[0] = ``x0`` or a draw
    from the stationary covariance."""
    nx = phi.shape[0]
    x = _sqrt_psd(stationary_covariance(phi, q)) @ rng.standard_normal(nx) if x0 is None else x0
    e = rng.standard_normal((n, nx)) @ _sqrt_psd(q).T
    return _lti_recursion(np.ascontiguousarray(phi), np.asarray(x, dtype=np.float64), e)


@njit(cache=True)
def _lti_recursion(
    phi: NDArray[np.float64], x0: NDArray[np.float64], e: NDArray[np.float64]
) -> NDArray[np.float64]:  # pragma: no cover - compiled
    """out[0] = x0, out[k+1] = Φ out[k] + e[k] (compiled: a snapshot's 200-Hz grid of a
    21-state system took 4 ms a call in a Python loop)."""
    n, nx = e.shape
    out = np.empty((n, nx))
    x = x0.copy()
    for k in range(n):
        out[k] = x
        y = e[k].copy()
        for i in range(nx):
            acc = 0.0
            for j in range(nx):
                acc += phi[i, j] * x[j]
            y[i] += acc
        x = y
    return out


def second_order(
    omega_rad_s: float, zeta: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(A, B) of x'' + 2ζω x' + ω² x = ω² u, states (x, x')."""
    a = np.array([[0.0, 1.0], [-(omega_rad_s**2), -2.0 * zeta * omega_rad_s]])
    return a, np.array([[0.0], [omega_rad_s**2]])


# ------------------------------------------------------------------- the phase's full system
def mixing_matrix(model: ModelParams) -> NDArray[np.float64]:
    """Actuators (mra1, mra2, mra3, tra) from control axes (collective, longitudinal, lateral,
    pedal) [-]: an MRA at azimuth ψ moves z_c + cos ψ z_lon + sin ψ z_lat."""
    m = np.zeros((4, 4))
    for i, psi in enumerate(np.radians(model.swashplate_azimuth_deg)):
        m[i, :3] = (1.0, math.cos(psi), math.sin(psi))
    m[3, 3] = 1.0
    return m


def axis_speed_rms_m_s(condition: Condition) -> tuple[float, float, float, float]:
    """Pilot RMS speed per control axis [m/s] giving the condition's actuator RMS speeds: with
    equal collective and cyclic activity a, each MRA moves with RMS √2·a."""
    a = float(np.mean(condition.speed_rms_m_s[:3])) / math.sqrt(2.0)
    return a, a, a, float(condition.speed_rms_m_s[3])


def phase_system(
    phase: Phase,
    condition: Condition,
    model: ModelParams,
    pilot_intensity: float = 1.0,
    environment_intensity: float = 1.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(A, B) of the phase's 21-state system (gusts, pilot, stabilisation) driven by 7 unit
    white noises (gust u, v, w; pilot per axis)."""
    a = np.zeros((N_STATES, N_STATES))
    b = np.zeros((N_STATES, N_NOISES))
    speed = max(phase.airspeed_m_s, model.min_convection_speed_m_s)
    scales, sigmas = dryden_low_altitude(phase.altitude_m, model.w20_light_m_s)
    c_gust = np.zeros((3, N_STATES))
    for g, (lo, n_st) in enumerate(((0, 1), (1, 2), (3, 2))):
        ag, bg, cg = dryden_state_space(
            GUSTS[g], sigmas[g] * environment_intensity, scales[g], speed
        )
        a[lo : lo + n_st, lo : lo + n_st] = ag
        b[lo : lo + n_st, g : g + 1] = bg
        c_gust[g, lo : lo + n_st] = cg[0]
    omega_p = 2.0 * math.pi * phase.pilot_bandwidth_hz
    zeta_p = model.pilot_damping
    rms = axis_speed_rms_m_s(condition)
    ap, _ = second_order(omega_p, zeta_p)
    omega_s = 2.0 * math.pi * model.stabilisation_bandwidth_hz
    as_, bs = second_order(omega_s, model.stabilisation_damping)
    gust_of_axis = (2, 0, 1, 1)  # collective <- w, longitudinal <- u, lateral <- v, pedal <- v
    for j in range(4):
        i = _PILOT0 + 2 * j
        a[i : i + 2, i : i + 2] = ap
        s_v = rms[j] * phase.pilot_scale * pilot_intensity
        b[i + 1, 3 + j] = s_v * math.sqrt(4.0 * zeta_p * omega_p)
        i = _STAB0 + 2 * j
        a[i : i + 2, i : i + 2] = as_
        a[i : i + 2, :] += (
            bs * model.gust_gain_m_per_m_s[j] @ c_gust[gust_of_axis[j] : gust_of_axis[j] + 1]
        )
    return a, b


def _outputs() -> tuple[NDArray[np.float64], ...]:
    """Output matrices on the state: axis position and speed of the pilot and of the
    stabilisation, and the three gusts [m, m/s]."""
    pilot_x = np.zeros((4, N_STATES))
    pilot_v = np.zeros((4, N_STATES))
    stab_x = np.zeros((4, N_STATES))
    stab_v = np.zeros((4, N_STATES))
    for j in range(4):
        pilot_x[j, _PILOT0 + 2 * j] = pilot_v[j, _PILOT0 + 2 * j + 1] = 1.0
        stab_x[j, _STAB0 + 2 * j] = stab_v[j, _STAB0 + 2 * j + 1] = 1.0
    gust = np.zeros((3, N_STATES))
    gust[0, 0] = 1.0
    gust[1, 1:3] = (_SQRT3, 1.0 - _SQRT3)
    gust[2, 3:5] = (_SQRT3, 1.0 - _SQRT3)
    return pilot_x, pilot_v, stab_x, stab_v, gust


# ------------------------------------------------------------------------------- sequences
@dataclass(frozen=True)
class MissionCommands:
    """Actuator command sequence of a flight (or of one phase).

    Attributes: ``mission``; ``phases`` (the drawn :class:`FlightPhase` entries); ``time_s``
    (n,) [s]; ``phase_index`` (n,) index into ``phases``; ``position_m`` and ``speed_m_s``
    (n, 4) demanded actuator position [m] and speed [m/s] (mra1, mra2, mra3, tra);
    ``pilot_position_m``, ``stabilisation_position_m`` and ``trim_m`` (n, 4) per control axis
    (collective, longitudinal, lateral, pedal) [m]; ``gust_m_s`` (n, 3) gusts u, v, w [m/s].
    """

    mission: str
    phases: tuple[FlightPhase, ...]
    time_s: NDArray[np.float64]
    phase_index: NDArray[np.int64]
    position_m: NDArray[np.float64]
    speed_m_s: NDArray[np.float64]
    pilot_position_m: NDArray[np.float64]
    stabilisation_position_m: NDArray[np.float64]
    trim_m: NDArray[np.float64]
    gust_m_s: NDArray[np.float64]

    def to_pandas(self) -> Any:
        """One row per sample: time, phase name, actuator positions and speeds, gusts."""
        # lazy: pandas (about 0.4 s) only for the table
        import pandas as pd

        data: dict[str, Any] = {
            "time_s": self.time_s,
            "phase": [self.phases[i].phase.name for i in self.phase_index],
        }
        for i, a in enumerate(ACTUATORS):
            data[f"x_cmd_{a}_m"] = self.position_m[:, i]
            data[f"v_cmd_{a}_m_s"] = self.speed_m_s[:, i]
        for g, name in enumerate(GUSTS):
            data[f"gust_{name}_m_s"] = self.gust_m_s[:, g]
        return pd.DataFrame(data)

    def plot(self, path: str | Path | None = None) -> Any:
        """Figure of the phases over time and the actuator commands; saved if ``path``."""
        return plot_mission(self, path)


def _trim(
    flight: tuple[FlightPhase, ...], t: NDArray[np.float64], transition_s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Trim position [m] and speed [m/s] per axis at times ``t``: raised-cosine ramps from one
    phase's trim to the next's, over min(transition, half the phase) after each boundary."""
    pos = np.empty((t.size, 4))
    vel = np.zeros((t.size, 4))
    prev = np.asarray(flight[0].phase.trim_m)
    for fp in flight:
        sel = (t >= fp.start_s) & (t < fp.start_s + fp.duration_s)
        new = np.asarray(fp.phase.trim_m)
        ramp = min(transition_s, 0.5 * fp.duration_s)
        s = np.clip((t[sel] - fp.start_s) / ramp, 0.0, 1.0) if ramp > 0 else np.ones(sel.sum())
        pos[sel] = prev + np.outer(0.5 * (1.0 - np.cos(np.pi * s)), new - prev)
        if ramp > 0:
            vel[sel] = np.outer(0.5 * np.pi / ramp * np.sin(np.pi * s), new - prev)
        prev = new
    last = t >= flight[-1].start_s + flight[-1].duration_s
    pos[last] = prev
    return pos, vel


def command_sequence(
    mission: Mission,
    flight: tuple[FlightPhase, ...],
    model: ModelParams,
    dt_s: float,
    rng: np.random.Generator,
    pilot_intensity: float = 1.0,
    environment_intensity: float = 1.0,
    conditions: dict[str, Condition] | None = None,
) -> MissionCommands:
    """The command sequence of ``flight`` sampled every ``dt_s`` [s]: one continuous state
    carried across the phases (each phase its own Φ, Q_d), stationary at the first sample."""
    table = default_conditions() if conditions is None else conditions
    end = flight[-1].start_s + flight[-1].duration_s
    n = int(math.floor(end / dt_s)) + 1
    t: NDArray[np.float64] = np.arange(n, dtype=np.float64) * dt_s
    idx = np.zeros(n, dtype=np.int64)
    states = np.empty((n, N_STATES))
    x: NDArray[np.float64] | None = None
    for j, fp in enumerate(flight):
        k0 = int(math.ceil(fp.start_s / dt_s - 1e-9))
        k1 = (
            n
            if j == len(flight) - 1
            else int(math.ceil((fp.start_s + fp.duration_s) / dt_s - 1e-9))
        )
        if k1 <= k0:
            continue
        a, b = phase_system(
            fp.phase, table[fp.phase.condition], model, pilot_intensity, environment_intensity
        )
        phi, q = discretise(a, b, dt_s)
        block = run_lti(phi, q, k1 - k0 + 1, rng, x)
        states[k0:k1] = block[:-1]
        x = block[-1]
        idx[k0:k1] = j
    pilot_x, pilot_v, stab_x, stab_v, gust = _outputs()
    trim_x, trim_v = _trim(flight, t, model.transition_s)
    px = states @ pilot_x.T
    sx = states @ stab_x.T
    axis_x = trim_x + px + sx
    axis_v = trim_v + states @ pilot_v.T + states @ stab_v.T
    mix = mixing_matrix(model)
    return MissionCommands(
        mission=mission.name,
        phases=flight,
        time_s=t,
        phase_index=idx,
        position_m=axis_x @ mix.T,
        speed_m_s=axis_v @ mix.T,
        pilot_position_m=px,
        stabilisation_position_m=sx,
        trim_m=trim_x,
        gust_m_s=states @ gust.T,
    )


def phase_speed_demands(
    mission: Mission,
    phase: Phase,
    model: ModelParams,
    duration_s: float,
    dt_s: float,
    rng: np.random.Generator,
    pilot_intensity: float = 1.0,
    environment_intensity: float = 1.0,
    max_speed_m_s: float = 0.15,
) -> NDArray[np.float64]:
    """Demanded actuator speeds (n_steps + 1, 4) [m/s] of a stationary snapshot of ``phase``,
    ``duration_s`` [s] on the integrator grid ``dt_s`` [s]: synthesised on the model's command
    grid and interpolated (as :func:`~pcm_phm.scenarios.conditions.demanded_speeds`, with the
    same soft servo-rate limit)."""
    n = int(round(duration_s / dt_s)) + 1
    t = np.arange(n) * dt_s
    dt_cmd = min(model.command_step_s, dt_s * 10.0)
    span = (n - 1) * dt_s + 2.0 * dt_cmd
    cmd = command_sequence(
        mission,
        (FlightPhase(phase, 0.0, span),),
        model,
        dt_cmd,
        rng,
        pilot_intensity,
        environment_intensity,
    )
    out = np.empty((n, 4))
    for i in range(4):
        v = max_speed_m_s * np.tanh(cmd.speed_m_s[:, i] / max_speed_m_s)
        out[:, i] = np.interp(t, cmd.time_s, v)
    return out
