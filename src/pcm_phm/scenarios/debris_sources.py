"""Where the HP filter's debris comes from, and how much of it reaches the filter
(the documented table ``debris_sources.toml``; docs/missions.md "Debris sources").

A mission fleet's filter clogs with the debris of three sources (:data:`SOURCES`):

* **pump** — Archard's law ``dV/dt = k F v / H`` on the axial piston pump's three sliding pairs
  (Ivantysyn & Ivantysynova 2001, ch. 5), from its simulated outlet pressure and swash angle:
  the pistons in their bores (side force ``p A_p tan(theta)`` reacted at two lands, sliding at
  the stroke speed, mean ``(2/pi) omega R tan(theta)``), the slippers on the swash plate (the
  hydrostatic balance's residual of ``p A_p / cos(theta)``, at ``omega R``) and the barrel on the
  valve plate (the residual of the clamping ``(n/2) p A_p``, at ``omega r_vp``); each contact
  carries only its asperity share of the load (:func:`pump_wear_rate`).
* **actuators** — the seed model's rod and piston seals, ``F = f_seal (p_s + p_load) A`` on the
  simulated speeds, with the rotor's n/rev vibration as a micro-slip of amplitude ``X`` superposed
  on the commanded speed ``v``: the phase mean of ``|v + 2 pi f X cos|`` in closed form
  (:func:`mean_abs_with_oscillation`). A vibration does not act as a load factor: Archard's law is
  linear in the load, so a zero-mean load oscillation adds no wear; what it adds is sliding.
* **ingress** — fluid topped up at servicing (the reservoir's on/off level switch reads low after
  the external leakage has drained the volume between the reservoir's nominal fill and the
  switch), carrying the servicing fluid's particles
  (:class:`~pcm_phm.scenarios.usage.Servicing`).

Each source's debris has a volume-weighted lognormal size distribution; the HP and LP filters
capture by size, ``beta(d) = 1 + (beta_rated - 1)(d / d_rated)^slope`` (:func:`capture_fraction`).
The circuit is a loop, pump -> HP filter -> users -> LP filter -> reservoir -> pump: a particle
entering before the HP filter ends in it with probability ``e_H / (1 - (1 - e_H)(1 - e_L))``,
one entering the return line first passes the LP filter (``(1 - e_L)`` times that), so every
particle ends in one of the two filters (:func:`hp_capture_probability`; the passes take
seconds, the clogging months). The pump's debris enters both ways (``delivery_share`` with the
delivery, the rest with the case drain), the actuators' the return line, the servicing fluid the
reservoir. What the HP filter captures of a source is its volume times the size-averaged
probability, with the Sauter mean diameter of what it captures (:func:`source_transport`); the
deposit's effective diameter is the captured volume's Sauter mean over the sources (the blocking
law and Carman-Kozeny both scale with the specific surface, 6/d).

The oil temperature of each flight's phases scales the wear of the lubricated contacts by the film
factor ``(mu_ref / mu)^n`` (:func:`film_factor`): a thinner film on a hot day, more wear.

A unit's own debris parameters (:func:`draw_unit_debris`) vary by the table's ``[spread]``:
its spread of lives then comes from these and from its flying, not from an imposed spread.
"""

from __future__ import annotations

import functools
import math
import tomllib
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pcm_phm.errors import InputError

SOURCES = ("pump", "actuators", "ingress")
"""The debris sources of a mission fleet, in the order of every per-source array."""
WEAR_SOURCES = ("pump", "actuators")
"""The sources whose debris is wear (the calibrated Archard coefficient scales them)."""
G_M_S2 = 9.80665
QUADRATURE_NODES = 24  # Gauss-Hermite nodes of the size averages (the default table's shares
# within 4e-6 and diameters within 2e-4, relative, of an adaptive quadrature)


@dataclass(frozen=True)
class DebrisSources:
    """The table ``debris_sources.toml`` (values in SI; see its sources)."""

    hardness_pump_pa: float
    hardness_seal_pa: float
    film_exponent: float
    film_reference_c: float
    bore_land_factor: float
    slipper_residual: float
    valve_plate_residual: float
    valve_plate_radius_ratio: float
    asperity_share_bore: float
    asperity_share_faces: float
    delivery_share: float
    seal_area_fraction: float
    asperity_share: float
    nrev_frequency_hz: float
    relative_motion_share: float
    nrev_g: dict[str, float]
    pump_median_m: float
    pump_gsd: float
    actuators_median_m: float
    actuators_gsd: float
    ingress_median_m: float
    ingress_gsd: float
    hp_rated_diameter_m: float
    hp_rated_beta: float
    lp_rated_diameter_m: float
    lp_rated_beta: float
    beta_slope: float
    external_leak_m3_per_fh: float
    fluid_particle_volume_fraction: float
    wear_coefficient_rel_std: float
    size_rel_std: float
    lp_beta_rel_std: float
    external_leak_rel_std: float

    def median_m(self, source: str) -> float:
        return float(getattr(self, f"{source}_median_m"))

    def gsd(self, source: str) -> float:
        return float(getattr(self, f"{source}_gsd"))


_SHARES = {
    "slipper_residual", "valve_plate_residual", "asperity_share_bore", "asperity_share_faces",
    "delivery_share", "seal_area_fraction", "asperity_share", "relative_motion_share",
}  # fmt: skip


def load_debris_sources(path: str | Path | None = None) -> DebrisSources:
    """The debris-source table (default: the packaged ``debris_sources.toml``), every entry
    checked: a share in [0, 1], the film's reference temperature finite, every other number
    finite and > 0 (a gsd > 1, a beta > 1), the n/rev levels >= 0 [g] for conditions of the
    condition table."""
    from pcm_phm.scenarios.conditions import default_conditions

    if path is None:
        text = resources.files("pcm_phm.scenarios").joinpath("debris_sources.toml").read_text()
        origin = "debris_sources"
    else:
        text, origin = Path(path).read_text(encoding="utf-8"), str(path)
    flat: dict[str, Any] = {}
    for section, table in tomllib.loads(text).items():
        for key, entry in table.items():
            flat[key] = entry["value"] if isinstance(entry, dict) else entry
            flat[f"_{key}_path"] = f"{origin}.{section}.{key}"
    names = [f.name for f in fields(DebrisSources)]
    missing = [n for n in names if n not in flat]
    if missing:
        raise InputError(
            f"{origin}.{_default_section(missing[0])}.{missing[0]}", "(missing)",
            "a value (see the default table)",
        )  # fmt: skip
    known = set(default_conditions())
    out: dict[str, Any] = {}
    for n in names:
        v, where = flat[n], flat[f"_{n}_path"]
        if n == "nrev_g":
            if not isinstance(v, dict):
                raise InputError(where, v, "a table condition -> n/rev level >= 0 [g]")
            for cond, x in v.items():
                if cond not in known or not _positive(x, 0.0):
                    raise InputError(
                        f"{where}.{cond}",
                        x,
                        f"an n/rev level >= 0 [g] of a condition of {sorted(known)}",
                    )
            out[n] = {str(k): float(x) for k, x in v.items()}
            continue
        if n == "film_reference_c":
            if not _positive(v, -math.inf):
                raise InputError(where, v, "a finite temperature [degC]")
            out[n] = float(v)
            continue
        lo = 1.0 if n.endswith(("_gsd", "_beta")) else 0.0
        ok = _positive(v, lo) and (n not in _SHARES or v <= 1.0)
        if not ok or (n not in _SHARES and v == lo):
            allowed = "a share in [0, 1]" if n in _SHARES else f"a finite number > {lo:g}"
            raise InputError(where, v, allowed)
        out[n] = float(v)
    return DebrisSources(**out)


def _default_section(name: str) -> str:
    """The section of the packaged table that holds ``name`` (for an error's field path)."""
    text = resources.files("pcm_phm.scenarios").joinpath("debris_sources.toml").read_text()
    for section, table in tomllib.loads(text).items():
        if name in table:
            return section
    return "?"


def _positive(v: Any, lo: float) -> bool:
    return not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v) and v >= lo


@functools.lru_cache(maxsize=1)
def default_debris_sources() -> DebrisSources:
    """The packaged table (loaded once)."""
    return load_debris_sources()


# -- size-resolved capture and transport ---------------------------------------------------------


def capture_fraction(
    d_m: NDArray[np.float64] | float, rated_diameter_m: float, rated_beta: float, slope: float
) -> NDArray[np.float64]:
    """Single-pass capture of particles of diameter ``d_m`` [m]: ``1 - 1/beta(d)``, with
    ``beta(d) = 1 + (beta_rated - 1)(d / d_rated)^slope`` (so ``beta(d_rated) = beta_rated``)."""
    d = np.asarray(d_m, dtype=float)
    beta = 1.0 + (rated_beta - 1.0) * (d / rated_diameter_m) ** slope
    return np.asarray(1.0 - 1.0 / beta)


def hp_capture_probability(
    d_m: NDArray[np.float64] | float, src: DebrisSources, lp_beta_factor: float = 1.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Probability that a particle of diameter ``d_m`` ends in the HP filter, entering the loop
    (before the HP filter, before the LP filter): ``e_H / (1 - (1 - e_H)(1 - e_L))`` and
    ``(1 - e_L)`` times it. ``lp_beta_factor`` scales the LP element's rated beta - 1 (a unit's
    element). The rest ends in the LP filter."""
    d = np.asarray(d_m, dtype=float)
    e_h = capture_fraction(d, src.hp_rated_diameter_m, src.hp_rated_beta, src.beta_slope)
    lp_beta = 1.0 + (src.lp_rated_beta - 1.0) * lp_beta_factor
    e_l = capture_fraction(d, src.lp_rated_diameter_m, lp_beta, src.beta_slope)
    denom = 1.0 - (1.0 - e_h) * (1.0 - e_l)
    tiny = denom < 1e-12  # both filters pass nearly all of it: the same ratio in beta - 1
    with np.errstate(invalid="ignore", divide="ignore"):
        before_hp = np.where(tiny, 0.0, e_h / np.where(tiny, 1.0, denom))
    if np.any(tiny):
        a = (src.hp_rated_beta - 1.0) * (d / src.hp_rated_diameter_m) ** src.beta_slope
        b = (lp_beta - 1.0) * (d / src.lp_rated_diameter_m) ** src.beta_slope
        before_hp = np.where(tiny, a * (1.0 + b) / (a + b + a * b), before_hp)
    return np.asarray(before_hp), np.asarray((1.0 - e_l) * before_hp)


@functools.lru_cache(maxsize=1)
def _hermite() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    z, w = np.polynomial.hermite_e.hermegauss(QUADRATURE_NODES)
    return z, w / w.sum()


def size_nodes(median_m: float, gsd: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(diameters [m], weights summing to 1) of the volume-weighted lognormal size distribution
    (median ``median_m``, geometric std ``gsd``) at the Gauss-Hermite nodes: a size average is
    ``sum(w f(d))``."""
    z, w = _hermite()
    return median_m * np.exp(math.log(gsd) * z), w


@dataclass(frozen=True)
class UnitDebris:
    """One unit's debris parameters: per source (:data:`SOURCES`) its wear-coefficient factor and
    its median debris size [m]; its LP element's beta factor and its external leakage [m^3/h]."""

    wear_factor: tuple[float, float, float]
    median_m: tuple[float, float, float]
    lp_beta_factor: float
    external_leak_m3_per_fh: float


def nominal_unit_debris(src: DebrisSources) -> UnitDebris:
    """The nominal unit's debris parameters (every factor 1)."""
    return UnitDebris(
        (1.0, 1.0, 1.0), tuple(src.median_m(s) for s in SOURCES),  # type: ignore[arg-type]
        1.0, src.external_leak_m3_per_fh,
    )  # fmt: skip


def draw_unit_debris(src: DebrisSources, rng: np.random.Generator) -> UnitDebris:
    """A unit's debris parameters: lognormal factors of the table's ``[spread]`` (median 1) on
    each wear source's coefficient, each source's median size, the LP element's beta - 1 and the
    external leakage; eight draws in this order (the ingress has no wear coefficient: its factor
    is 1, its draw kept for the order)."""
    z = rng.standard_normal(8)
    k = tuple(
        math.exp(src.wear_coefficient_rel_std * z[i]) if s in WEAR_SOURCES else 1.0
        for i, s in enumerate(SOURCES)
    )
    med = tuple(
        src.median_m(s) * math.exp(src.size_rel_std * z[3 + i]) for i, s in enumerate(SOURCES)
    )
    return UnitDebris(
        k, med, math.exp(src.lp_beta_rel_std * z[6]),  # type: ignore[arg-type]
        src.external_leak_m3_per_fh * math.exp(src.external_leak_rel_std * z[7]),
    )  # fmt: skip


def source_transport(
    src: DebrisSources, unit: UnitDebris | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per source (:data:`SOURCES`): (the share of its debris volume the HP filter captures [-],
    the Sauter mean diameter of what it captures [m]). The pump's debris enters before the HP
    filter in ``delivery_share``, the rest with the case drain; the actuators' with the return;
    the servicing fluid's in the reservoir (before the HP filter)."""
    u = nominal_unit_debris(src) if unit is None else unit
    shares, d32 = np.zeros(len(SOURCES)), np.zeros(len(SOURCES))
    for i, s in enumerate(SOURCES):
        d, w = size_nodes(u.median_m[i], src.gsd(s))
        before_hp, after_users = hp_capture_probability(d, src, u.lp_beta_factor)
        if s == "pump":
            p = src.delivery_share * before_hp + (1.0 - src.delivery_share) * after_users
        elif s == "actuators":
            p = after_users
        else:
            p = before_hp
        shares[i] = float(np.sum(w * p))
        d32[i] = shares[i] / float(np.sum(w * p / d))
    return shares, d32


def effective_diameter(
    captured_m3: NDArray[np.float64], d32_m: NDArray[np.float64], default_m: float
) -> NDArray[np.float64]:
    """Sauter mean diameter [m] of a deposit of per-source captured volumes ``captured_m3``
    (..., n_sources) whose sources' captured Sauter diameters are ``d32_m``: total volume over
    total ``V_s / d_s``; ``default_m`` where nothing is captured yet."""
    v = np.asarray(captured_m3, dtype=float)
    total = v.sum(axis=-1)
    surface = (v / np.asarray(d32_m)).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(
            np.where(surface > 0, total / np.where(surface > 0, surface, 1.0), default_m)
        )


# -- wear rates of the contacts ------------------------------------------------------------------


def film_factor(mu_pa_s: Any, mu_ref_pa_s: float, exponent: float) -> NDArray[np.float64]:
    """Wear factor of a lubricated contact at viscosity ``mu_pa_s`` [Pa s]: ``(mu_ref / mu)^n``."""
    return np.asarray((mu_ref_pa_s / np.asarray(mu_pa_s, dtype=float)) ** exponent)


def pump_wear_rate(
    p_outlet_pa: Any,
    theta_rad: Any,
    n_pistons: int,
    piston_area_m2: float,
    pitch_radius_m: float,
    speed_rad_s: float,
    src: DebrisSources,
) -> float:
    """Pump wear volume per second at unit Archard coefficient [m^3/s]: the time mean over the
    samples of the three pairs' ``share F v / H`` (module docstring), at the outlet gauge
    pressure ``p_outlet_pa`` and swash angle ``theta_rad`` (arrays of one snapshot)."""
    p = np.maximum(np.asarray(p_outlet_pa, dtype=float), 0.0)
    th = np.abs(np.asarray(theta_rad, dtype=float))
    force = p * piston_area_m2 * (0.5 * n_pistons)  # the delivery-stroke pistons' axial load
    tan, cos = np.tan(th), np.cos(th)
    bore = (
        src.asperity_share_bore * src.bore_land_factor * force * tan
        * (2.0 / math.pi) * speed_rad_s * pitch_radius_m * tan
    )  # fmt: skip
    slipper = (
        src.asperity_share_faces * src.slipper_residual * force / cos * speed_rad_s * pitch_radius_m
    )
    plate = (
        src.asperity_share_faces * src.valve_plate_residual * force
        * speed_rad_s * pitch_radius_m * src.valve_plate_radius_ratio
    )  # fmt: skip
    return float(np.mean(bore + slipper + plate)) / src.hardness_pump_pa


def mean_abs_with_oscillation(v_m_s: Any, amplitude_m_s: float) -> NDArray[np.float64]:
    """Mean over the oscillation's phase of ``|v + V cos(phi)|`` [m/s]: ``|v|`` when
    ``|v| >= V``, else ``(2/pi)(|v| asin(|v|/V) + sqrt(V^2 - v^2))`` (exact)."""
    a = np.abs(np.asarray(v_m_s, dtype=float))
    big = float(amplitude_m_s)
    if big <= 0.0:
        return a
    inside = np.minimum(a, big)
    slow = (2.0 / math.pi) * (inside * np.arcsin(inside / big) + np.sqrt(big * big - inside**2))
    return np.asarray(np.where(a >= big, a, slow))


def nrev_slip_speed_m_s(condition: str, src: DebrisSources) -> float:
    """Speed amplitude [m/s] of the n/rev micro-slip of a rod in its seal in ``condition``:
    ``2 pi f X``, with ``X = share a / (2 pi f)^2`` and ``a = sqrt(2) g_rms g``."""
    g_rms = src.nrev_g.get(condition, 0.0)
    omega = 2.0 * math.pi * src.nrev_frequency_hz
    return src.relative_motion_share * math.sqrt(2.0) * g_rms * G_M_S2 / omega


def actuator_wear_rate(
    p_supply_pa: Any,
    speeds_m_s: list[Any],
    load_pressure_pa: tuple[float, ...],
    areas_m2: tuple[float, ...],
    slip_m_s: float,
    src: DebrisSources,
) -> float:
    """Seal wear volume per second at unit Archard coefficient [m^3/s] over the actuators: the
    time mean of ``share f_seal (p_s + p_load) A mean|v + slip| / H`` (one snapshot's arrays)."""
    p_s = np.asarray(p_supply_pa, dtype=float)
    total = 0.0
    for v, p_load, area in zip(speeds_m_s, load_pressure_pa, areas_m2, strict=True):
        force = src.asperity_share * src.seal_area_fraction * (p_s + p_load) * area
        total += float(np.mean(force * mean_abs_with_oscillation(v, slip_m_s)))
    return total / src.hardness_seal_pa
