"""Assemble the compiled PCM model: pack parameters, initial state, run a snapshot.

:func:`pack_parameters` turns the typed :class:`~pcm_phm.physics.params.PCMParams`, the true
fluid law, the oil temperature and the HP-filter occlusion into the flat array the compiled
kernels of :mod:`pcm_phm.physics.network` read. :func:`run_snapshot` integrates one snapshot
given the demanded actuator speeds and returns the recorded channels. :func:`reference_solution`
integrates the same right-hand side (:func:`pcm_phm.physics.network.rhs`) with one of scipy's
adaptive solvers, the yardstick of the fixed-step integrator (tests, ``bench/simulator_speed.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pcm_phm.physics import network as nw
from pcm_phm.physics.fluid import P_ATM_PA, FluidLaw
from pcm_phm.physics.hp_filter import filter_coefficients
from pcm_phm.physics.params import PCMParams, PoppetValveParams


def _valve(P: dict[str, float], prefix: str, v: PoppetValveParams) -> None:
    a_seat = 0.25 * math.pi * v.seat_diameter_m**2
    P[f"{prefix}_as"] = a_seat
    P[f"{prefix}_ds"] = v.seat_diameter_m
    P[f"{prefix}_m"] = v.mass_kg
    P[f"{prefix}_c"] = v.damping_n_s_m
    P[f"{prefix}_k"] = v.stiffness_n_m
    P[f"{prefix}_x0"] = v.crack_pressure_pa * a_seat / v.stiffness_n_m
    P[f"{prefix}_xmax"] = v.max_lift_m
    P[f"{prefix}_cd"] = v.cd_max
    P[f"{prefix}_lamc"] = v.flow_number_crit
    P[f"{prefix}_cosj"] = math.cos(v.jet_angle_rad)
    P[f"{prefix}_leak"] = v.leak_area_m2


def pack_parameters(params: PCMParams, fluid: FluidLaw, temperature_c: float, occlusion: float,
                    load_pressure_pa: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
                    ) -> NDArray[np.float64]:
    """Flat parameter array for the compiled kernels.

    ``fluid`` is the true (possibly perturbed) law; ``temperature_c`` [degC] fixes viscosity and
    density for the snapshot; ``occlusion`` [-] the HP filter's layer-1 open-area loss;
    ``load_pressure_pa`` [Pa] the load pressure F/A of each actuator.
    """
    rho = float(fluid.density_kg_m3(temperature_c))
    nu = float(fluid.kinematic_viscosity_m2s(temperature_c))
    mu = rho * nu
    pp = params.pump
    P: dict[str, float] = {
        "rho": rho, "nu": nu, "mu": mu,
        "beta_l": fluid.beta_liquid_pa, "beta_dp": fluid.beta_dp, "air0": fluid.air_fraction,
        "poly_n": fluid.polytropic_n, "patm": P_ATM_PA,
        "n_pist": float(pp.n_pistons), "omega": pp.speed_rad_s,
        "a_piston": 0.25 * math.pi * pp.piston_diameter_m**2, "r_pitch": pp.pitch_radius_m,
        "th_max": pp.theta_max_rad,
        "g_case": pp.leak_conductance_m3_s_pa * pp.leak_ref_viscosity_pa_s / mu,
        "port_eps": pp.port_smoothing,
    }
    c = params.compensator
    P.update({"comp_crack": c.crack_pressure_pa + P_ATM_PA, "comp_full": c.full_off_pressure_pa + P_ATM_PA,
              "comp_wn": c.natural_frequency_rad_s, "comp_zeta": c.damping_ratio,
              "comp_on": 1.0 if c.enabled else 0.0})
    _valve(P, "cv", params.check_valve)
    _valve(P, "rv", params.relief_valve)
    coef = filter_coefficients(params.hp_filter, occlusion, mu, rho)
    P["f_a"], P["f_b"] = coef.a, coef.b
    o = params.orifice
    P.update({"or_area": 0.25 * math.pi * o.diameter_m**2, "or_dh": o.diameter_m, "or_cd": o.cd_max,
              "or_lamc": o.flow_number_crit})
    sl, rl = params.supply_line, params.return_line
    P.update({"sl_len": sl.length_m, "sl_d": sl.diameter_m, "sl_k": sl.k_local,
              "rl_len": rl.length_m, "rl_d": rl.diameter_m, "rl_k": rl.k_local})
    lp = params.lp_filter
    P.update({"lp_a": lp.laminar_coeff_1_m3 * mu, "lp_b": lp.turb_coeff_1_m4 * rho,
              "lp_crack": lp.bypass_crack_pa, "lp_g": lp.bypass_conductance_m3_s_pa})
    r = params.reservoir
    P.update({"res_p0": r.precharge_pa, "res_k": r.spring_rate_pa_m3, "res_v0": r.nominal_volume_m3})
    a = params.actuators
    visc_scale = pp.leak_ref_viscosity_pa_s / mu
    for i in range(4):
        P[f"act_area{i}"] = a.area_m2[i]
        P[f"act_amax{i}"] = a.max_valve_area_m2[i]
        P[f"act_glam{i}"] = a.leak_laminar_m3_s_pa[i] * visc_scale
        P[f"act_alt{i}"] = a.leak_turb_area_m2[i]
        P[f"act_pload{i}"] = load_pressure_pa[i]
    n = params.numerics
    sv = params.shutoff_valves
    P.update({"gain_circuit": sv.circuit_gain, "gain_utility": sv.utility_gain,
              "util_area": sv.utility_area_m2})
    P.update({"valve_cd": a.valve_cd, "stop_k": n.stop_stiffness_n_m, "stop_w": n.stop_width_m,
              "v1": pp.outlet_volume_m3,
              "v2": params.check_valve.downstream_volume_m3 + params.hp_filter.housing_volume_m3,
              "v3": params.hp_filter.outlet_volume_m3, "v4": o.volume_m3, "v5": sl.end_volume_m3,
              "v6": rl.head_volume_m3, "v7": rl.end_volume_m3,
              "newton_tol": n.newton_tol_pa, "newton_iter": float(n.newton_max_iter)})
    missing = set(nw.PARAM_NAMES) - set(P)
    if missing:  # pragma: no cover - programming error
        raise KeyError(f"unpacked parameters: {sorted(missing)}")
    return np.array([P[k] for k in nw.PARAM_NAMES], dtype=np.float64)


def initial_state(params: PCMParams, P: NDArray[np.float64], q_demand_m3_s: float) -> NDArray[np.float64]:
    """A state near the operating point: HP nodes at the compensator setting, LP nodes near the
    reservoir pressure, swashplate at the stroke delivering ``q_demand_m3_s`` [m^3/s]."""
    y = np.zeros(nw.N_STATES)
    p_hp = 0.5 * (P[nw.P_CCRACK] + P[nw.P_CFULL])
    p_lp = P[nw.P_PATM] + P[nw.P_RESP0]
    y[0:5] = p_hp
    y[5:7] = p_lp + 1.0e5
    y[nw.Y_QSL] = q_demand_m3_s
    y[nw.Y_QRL] = q_demand_m3_s
    pp = params.pump
    a_p = 0.25 * math.pi * pp.piston_diameter_m**2
    tan_t = q_demand_m3_s * math.pi / (pp.n_pistons * a_p * pp.speed_rad_s * pp.pitch_radius_m)
    y[nw.Y_TH] = min(math.atan(max(tan_t, 0.0)), pp.theta_max_rad)
    y[nw.Y_XCV] = params.check_valve.max_lift_m
    y[nw.Y_VRES] = params.reservoir.nominal_volume_m3
    return y


@dataclass(frozen=True)
class Snapshot:
    """Recorded channels of one integrated snapshot (integrator-rate means over ``decim`` steps).

    Attributes: ``time_s`` (n,) [s], ``channels`` (n, N_CHANNELS) in the units of
    :data:`pcm_phm.physics.network.CHANNELS`, ``final_state``, ``newton_iterations``, ``dt_s``.
    """

    time_s: NDArray[np.float64]
    channels: NDArray[np.float64]
    final_state: NDArray[np.float64]
    newton_iterations: int
    dt_s: float

    def channel(self, name: str) -> NDArray[np.float64]:
        """One recorded channel by name (see ``network.CHANNELS``)."""
        return self.channels[:, nw.CHANNELS.index(name)]


def run_snapshot(P: NDArray[np.float64], y0: NDArray[np.float64], vd_grid: NDArray[np.float64],
                 dt_s: float, decim: int = 1, t0_s: float = 0.0) -> Snapshot:
    """Integrate with the compiled IMEX scheme; ``vd_grid`` (n_steps + 1, 4) [m/s]."""
    n_steps = vd_grid.shape[0] - 1
    out, yf, iters = nw.integrate(np.ascontiguousarray(y0, dtype=np.float64), float(t0_s), float(dt_s),
                                  int(n_steps), np.ascontiguousarray(vd_grid, dtype=np.float64), P,
                                  int(decim))
    t = np.asarray(t0_s + dt_s * decim * (np.arange(out.shape[0]) + 1.0) - 0.5 * dt_s * (decim - 1),
                   dtype=np.float64)
    return Snapshot(t, out, yf, int(iters), float(dt_s))


@dataclass(frozen=True)
class ReferenceSolution:
    """States of a scipy ``solve_ivp`` run of :func:`pcm_phm.physics.network.rhs`.

    Attributes: ``time_s`` (n,) [s]; ``states`` (n, N_STATES) in the units of the state vector;
    ``nfev`` right-hand-side and ``njev`` Jacobian evaluations; ``success``.
    """

    time_s: NDArray[np.float64]
    states: NDArray[np.float64]
    nfev: int
    njev: int
    success: bool

    def pump_flow_m3s(self, P: NDArray[np.float64]) -> NDArray[np.float64]:
        """Instantaneous pump delivery [m^3/s] at each output time."""
        om = P[nw.P_OMEGA]
        return np.array([nw.pump_delivery(om * t, y[nw.Y_TH], y[nw.Y_THD], P)
                         for t, y in zip(self.time_s, self.states, strict=True)])


def reference_solution(P: NDArray[np.float64], y0: NDArray[np.float64], vd_grid: NDArray[np.float64],
                       dt_in_s: float, t_eval_s: NDArray[np.float64], *, t0_s: float = 0.0,
                       method: str = "Radau", rtol: float = 1.0e-7,
                       atol: NDArray[np.float64] | None = None) -> ReferenceSolution:
    """Integrate :func:`~pcm_phm.physics.network.rhs` from ``y0`` at ``t0_s`` [s] to
    ``t_eval_s[-1]`` with scipy's ``solve_ivp(method=...)`` (compiled right-hand side and
    finite-difference Jacobian). ``vd_grid`` (n, 4) [m/s] demanded speeds every ``dt_in_s`` [s]
    from ``t0_s``; ``atol`` defaults to ``rtol`` times the typical magnitude of each state."""
    # lazy: scipy.integrate only for the reference solution (tests, bench)
    from scipy.integrate import solve_ivp

    vd = np.ascontiguousarray(vd_grid, dtype=np.float64)
    t_eval = np.asarray(t_eval_s, dtype=float)
    tol = rtol * nw.STATE_SCALES if atol is None else np.asarray(atol, dtype=float)
    args = (float(t0_s), float(dt_in_s), vd, P)
    kw = {} if method in ("RK45", "RK23", "DOP853") else {"jac": nw.rhs_jacobian}
    sol = solve_ivp(nw.rhs, (float(t0_s), float(t_eval[-1])), np.asarray(y0, dtype=float), method=method,
                    t_eval=t_eval, rtol=rtol, atol=tol, args=args, **kw)  # type: ignore[call-overload]
    states = np.asarray(sol.y, dtype=float).T
    return ReferenceSolution(np.asarray(sol.t, dtype=float), states, int(sol.nfev), int(sol.njev),
                             bool(sol.success))
