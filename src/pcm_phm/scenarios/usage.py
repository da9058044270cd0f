"""A unit flies missions, and its filter clogs from what the simulated PCM does (docs/missions.md).

The testing database's ``[testing] usage = "missions"`` replaces the hour-by-hour draw of
independent flight conditions with flights:

1. **Usage.** Each unit draws its mission mix, pilot intensity and environment (turbulence)
   intensity (:func:`pcm_phm.scenarios.missions.draw_usage`).
2. **Wear per phase.** One snapshot of every phase the unit flies is simulated with the unit's
   own parameters and intensities
   (:func:`pcm_phm.campaigns.debris_rates.phase_source_rates`): Archard's law on its pump's
   sliding pairs (simulated outlet pressure and swash angle) and on its actuators' seals
   (simulated speeds, supply pressure and the phase's n/rev micro-slip) gives the wear of each
   source per hour of that phase (:mod:`pcm_phm.scenarios.debris_sources`). The sampling error
   of one 1-s snapshot, measured on the nominal unit over 8 seeds with the seals alone: a
   phase's rate scattered by 7-33 % (median 16 %), the fleet mix's by 7.9 %.
3. **Flights.** Flights follow one another (:func:`fly`), each a mission drawn from the unit's
   mix, its phases and durations drawn from the mission table
   (:func:`pcm_phm.scenarios.missions.draw_flight`); a flight's wear is the sum over its phases
   of rate x duration x the film factor at that flight's oil temperature, times a
   flight-to-flight activity factor (the uncertainty table's ``speed_rel_std``, as the
   hour-by-hour draw uses), the one draw that also scales the pilot's inputs in the flight's
   monitoring snapshots; the fluid lost by external leakage is topped up when the level switch
   reads low, and its particles are the third source (:class:`Servicing`). What the HP filter
   holds of each source is its size-averaged capture. The time axis is operating hours,
   ground runs included.
4. **Oil temperature.** Each unit has a base climate and each flight its ambient temperature
   (:class:`ThermalModel`); the oil starts a flight at the ambient (a cold start at -40 degC is
   possible) and warms with a first-order lag towards the phase's operating temperature, raised
   on a hot day: the ground run is the warm-up, and a hot day's cruise reaches about 90 degC.
5. **Particle size.** Each source's debris has its own size distribution, each unit its own
   median sizes (the debris-source table's spread); the deposit's Sauter mean diameter follows
   from what the HP filter holds of each: the same volume clogs a filter faster when finer.
6. **Calibration.** The Archard coefficient is solved so that the nominal unit (nominal
   parameters and debris parameters, intensities 1) flying the fleet's nominal mix reaches its
   critical occlusion at the debris model's ``target_eol_fh`` (:func:`nominal_mission_rate`),
   the life at which 5 % of the fleet clogs by the replacement interval; every unit's life is
   then what its simulated flying and its own debris parameters give.

Nothing here reads a monitoring snapshot: the wear of a flight and its monitoring snapshots
share the unit and its flights, and the testing plan simulates the snapshots.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from pcm_phm.errors import InputError
from pcm_phm.scenarios.missions import (
    FlightPhase,
    Mission,
    MissionLibrary,
    Phase,
    Repeat,
    UnitUsage,
    draw_flight,
)

SECONDS_PER_HOUR = 3600.0


@dataclass(frozen=True)
class ThermalModel:
    """Ambient and oil temperatures of a mission fleet (all estimates but the limits).

    Attributes
    ----------
    base_mean_c, base_std_c : float
        A unit's base climate, its mean ambient temperature ~ N(mean, std) [degC]: the ISA
        sea-level 15 degC, and bases from arctic to desert coasts (estimate).
    daily_std_c : float
        Flight-to-flight ambient scatter about the base (season, time of day) [degC] (estimate).
    ambient_range_c : (float, float)
        Ambient limits [degC]: MIL-HDBK-310's basic cold (-40 degC at the 1 % level, the
        cold-start case of the missions' climate) and its hot extreme (49 degC).
    warmup_tau_s : float
        Time constant of the oil's warm-up from the ambient to its operating temperature [s]
        (estimate: 8 min, so a 5-15 min ground run brings the oil most of the way).
    hot_day_gain : float
        Rise of the steady operating oil temperature per degC of ambient above 15 degC [-]
        (estimate: an air-oil cooler holds its approach temperature, so the oil follows the air;
        the conditions' 35-55 degC are the ISA day's).
    """

    base_mean_c: float = 15.0
    base_std_c: float = 12.0
    daily_std_c: float = 8.0
    ambient_range_c: tuple[float, float] = (-40.0, 49.0)
    warmup_tau_s: float = 480.0
    hot_day_gain: float = 1.0

    def draw_base_c(self, rng: np.random.Generator) -> float:
        """A unit's base climate [degC]."""
        return self.base_mean_c + self.base_std_c * float(rng.standard_normal())

    def draw_ambient_c(self, base_c: float, rng: np.random.Generator) -> float:
        """One flight's ambient temperature [degC], clipped to :attr:`ambient_range_c`."""
        lo, hi = self.ambient_range_c
        return float(np.clip(base_c + self.daily_std_c * rng.standard_normal(), lo, hi))

    def oil_c(self, ambient_c: float, operating_c: float, since_start_s: float) -> float:
        """Oil temperature [degC] ``since_start_s`` into a flight at ``ambient_c``, warming
        towards ``operating_c`` (an ISA-day operating temperature) raised by the hot day."""
        steady = operating_c + self.hot_day_gain * (ambient_c - 15.0)
        return steady + (ambient_c - steady) * math.exp(
            -max(since_start_s, 0.0) / self.warmup_tau_s
        )


GROUND_CONDITION = "ground"
"""The condition of the phases flown on the ground (pre-flight run, deck turnaround, shutdown)."""


def phase_dynamics(phase: Phase) -> tuple[Any, ...]:
    """What a phase's simulated motion depends on (all but its name and durations): its
    condition, airspeed, altitude, pilot bandwidth and scale, and trim."""
    return (
        phase.condition, phase.airspeed_m_s, phase.altitude_m, phase.pilot_bandwidth_hz,
        phase.pilot_scale, tuple(phase.trim_m),
    )  # fmt: skip


def _expected_phase_seconds(mission: Mission) -> dict[str, float]:
    """Phase name -> its expected total time in one flight [s] (mean duration x expected count;
    a repeat block's count is uniform over its range)."""
    out: dict[str, float] = {}
    for item in mission.sequence:
        if isinstance(item, Repeat):
            n = 0.5 * (item.repeat[0] + item.repeat[1])
            names: tuple[str, ...] = item.phases
        else:
            n, names = 1.0, (item,)
        for name in names:
            out[name] = out.get(name, 0.0) + n * mission.phases[name].mean_duration_s
    return out


def mission_rate(mission: Mission, rates: dict[tuple[str, str], float]) -> float:
    """Expected captured debris per operating hour of ``mission`` [m^3/h]: the expected wear of
    a flight over its expected length."""
    secs = _expected_phase_seconds(mission)
    total_s = sum(secs.values())
    return sum(rates[(mission.name, p)] * s for p, s in secs.items()) / total_s


def nominal_mission_rate(
    library: MissionLibrary, rates: dict[tuple[str, str], float], mix: dict[str, float]
) -> float:
    """Captured debris per operating hour of a mix of flights ``mix`` (mission -> share of the
    flights) [m^3/h]: expected wear over expected time, per flight."""
    wear = time_s = 0.0
    for name, share in mix.items():
        if share > 0:
            secs = _expected_phase_seconds(library.mission(name))
            wear += share * sum(rates[(name, p)] * t for p, t in secs.items())
            time_s += share * sum(secs.values())
    return wear / time_s


@dataclass(frozen=True)
class FlightLog:
    """A unit's flights. ``start_fh``/``end_fh`` per flight [h]; ``mission`` per flight;
    ``phases`` per flight (:class:`FlightPhase`, times from the flight's start [s]);
    ``ambient_c`` per flight [degC] (NaN without a thermal model); ``activity`` per flight [-]
    (the factor on its wear; its monitoring snapshots' pilot intensity carries it too);
    ``knots_fh`` and ``wear_m3``: cumulative captured debris volume at every phase boundary
    (from 0 at 0 h), piecewise linear in between. With debris sources (:func:`fly`'s
    ``capture``), ``generated_m3`` (knots x sources): each source's cumulative debris volume
    [m^3] (``wear_m3`` = its captured share summed), ``capture`` the HP filter's captured share
    of each source [-] and ``top_ups_fh``: when the unit was topped up [h]."""

    start_fh: np.ndarray
    end_fh: np.ndarray
    mission: tuple[str, ...]
    phases: tuple[tuple[FlightPhase, ...], ...]
    ambient_c: np.ndarray
    activity: np.ndarray
    knots_fh: np.ndarray
    wear_m3: np.ndarray
    generated_m3: np.ndarray | None = None
    capture: np.ndarray | None = None
    top_ups_fh: np.ndarray | None = None

    def wear_at(self, t_fh: np.ndarray | float) -> np.ndarray:
        """Cumulative captured debris volume at ``t_fh`` [m^3]."""
        return np.interp(t_fh, self.knots_fh, self.wear_m3)

    def generated_at(self, t_fh: float) -> np.ndarray:
        """Cumulative debris volume of each source at ``t_fh`` [m^3] (a log with sources)."""
        g = self.generated_m3
        if g is None:
            raise ValueError("a flight log without debris sources")
        return np.array([np.interp(t_fh, self.knots_fh, g[:, j]) for j in range(g.shape[1])])

    def captured_at(self, t_fh: float) -> np.ndarray:
        """Cumulative debris of each source the HP filter has captured at ``t_fh`` [m^3]."""
        assert self.capture is not None
        return self.generated_at(t_fh) * self.capture

    def flight_at(self, t_fh: float) -> int:
        """Index of the flight flown at ``t_fh`` (the last one when ``t_fh`` is past the log)."""
        i = int(np.searchsorted(self.start_fh, t_fh, side="right")) - 1
        return min(max(i, 0), len(self.start_fh) - 1)


@dataclass(frozen=True)
class Servicing:
    """A unit's fluid servicing (:func:`fly`): it loses ``external_leak_m3_per_fh`` [m^3/h];
    after the flight in which the loss reaches ``level_switch_drop_m3`` [m^3] (the on/off level
    switch reads low) it is topped up with the lost volume, which brings
    ``particle_volume_fraction`` [-] of it in particles (the ingress source)."""

    external_leak_m3_per_fh: float
    level_switch_drop_m3: float
    particle_volume_fraction: float


def fly(
    usage: UnitUsage,
    library: MissionLibrary,
    rates: dict[tuple[str, str], Any],
    max_fh: float,
    rng: np.random.Generator,
    activity_rel_std: float = 0.0,
    thermal: ThermalModel | None = None,
    stop: Callable[[float, float, float], bool] | None = None,
    capture: np.ndarray | None = None,
    film: Callable[[Phase, float, float], float] | None = None,
    servicing: Servicing | None = None,
    diameters_m: np.ndarray | None = None,
) -> FlightLog:
    """Flights back to back until ``max_fh`` operating hours: each a mission of the unit's mix
    (:meth:`UnitUsage.draw_mission`), its phases drawn (:func:`draw_flight`); its wear the
    phases' ``rates`` [m^3/h] times their durations, times one activity factor per flight,
    ``max(0, 1 + activity_rel_std N(0, 1))``; with a ``thermal`` model, the unit's base
    climate is drawn first and each flight's ambient temperature after its phases.

    Debris sources: with ``capture`` (the HP filter's captured share per source [-]), a rate is
    a vector of the wear sources' generated debris [m^3/h], times ``film(phase, ambient_c,
    mid_s)`` (the flight's oil temperature in the phase, ``mid_s`` its midpoint from the
    flight's start; 1 without), and with ``servicing`` a last source, the servicing fluid's
    particles, added at each top-up; ``wear_m3`` is then the captured sum.

    ``stop(t_fh, wear_m3, diameter_m)``, asked after each flight with the hours, the captured
    debris so far and its Sauter mean diameter (from ``diameters_m``, each source's captured
    Sauter diameter; NaN without), ends the log early when it returns true: the flights flown
    are those of the full log (each flight's draws come after the previous flight's), only
    fewer."""
    if capture is None and (film is not None or servicing is not None or diameters_m is not None):
        raise InputError(
            "capture", None, "the captured share per source, with film, servicing or diameters_m"
        )
    width = max((np.atleast_1d(r).size for r in rates.values()), default=0)
    if servicing is not None and capture is not None and len(capture) != width + 1:
        raise InputError(
            "capture", list(capture),
            f"{width + 1} shares: one per wear source of the rates, then the servicing fluid's",
        )  # fmt: skip
    starts, ends, names, flights, ambient, activity = [], [], [], [], [], []
    base_c = thermal.draw_base_c(rng) if thermal is not None else math.nan
    share = np.zeros(0) if capture is None else np.asarray(capture, dtype=float)
    n_src = len(share)
    keys = list(rates)
    index = {key: i for i, key in enumerate(keys)}
    if n_src:  # a phase adds its weight (activity x film x hours) times its rates' vector
        table = np.zeros((len(keys) + 1, n_src))  # the last row: a top-up's knot, no wear
        for i, key in enumerate(keys):
            r = np.atleast_1d(np.asarray(rates[key], dtype=float))
            table[i, : len(r)] = r
        captured = (table @ share).tolist()
        # the captured debris' specific surface per phase weight (Sauter: volume / surface)
        surf = (table @ (share / diameters_m)).tolist() if diameters_m is not None else None
    area = 0.0
    knots, wear = [0.0], [0.0]
    weights, rows, ingress = [0.0], [len(keys)], [0.0]
    t_h, v = 0.0, 0.0
    lost, tops = 0.0, []
    while t_h < max_fh:
        name = usage.draw_mission(rng)
        phases = draw_flight(library.mission(name), rng)
        factor = max(0.0, 1.0 + activity_rel_std * float(rng.standard_normal()))
        amb = thermal.draw_ambient_c(base_c, rng) if thermal is not None else math.nan
        ambient.append(amb)
        activity.append(factor)
        starts.append(t_h)
        for fp in phases:
            hours = fp.duration_s / SECONDS_PER_HOUR
            if not n_src:
                v += factor * rates[(name, fp.phase.name)] * hours
            else:
                f = 1.0 if film is None else film(fp.phase, amb, fp.start_s + 0.5 * fp.duration_s)
                i = index[(name, fp.phase.name)]
                w = factor * f * hours
                v += w * captured[i]
                if surf is not None:
                    area += w * surf[i]
                weights.append(w)
                rows.append(i)
                ingress.append(0.0)
            knots.append(t_h + (fp.start_s + fp.duration_s) / SECONDS_PER_HOUR)
            wear.append(v)
        t_h = knots[-1]
        if servicing is not None and n_src:
            lost += servicing.external_leak_m3_per_fh * (t_h - starts[-1])
            if lost >= servicing.level_switch_drop_m3:  # the level switch: top up after landing
                dv = lost * servicing.particle_volume_fraction
                v += dv * float(share[-1])
                if surf is not None and diameters_m is not None:
                    area += dv * float(share[-1] / diameters_m[-1])
                lost = 0.0
                tops.append(t_h)
                knots.append(t_h)
                wear.append(v)
                weights.append(0.0)
                rows.append(len(keys))
                ingress.append(dv)
        ends.append(t_h)
        names.append(name)
        flights.append(phases)
        if stop is not None and stop(t_h, v, v / area if area > 0 else math.nan):
            break
    gen = None
    if n_src:
        gen = np.cumsum(np.asarray(weights)[:, None] * table[np.asarray(rows)], axis=0)
        if servicing is not None:
            gen[:, -1] += np.cumsum(ingress)
    return FlightLog(
        np.array(starts), np.array(ends), tuple(names), tuple(flights), np.array(ambient),
        np.array(activity), np.array(knots), np.array(wear),
        gen, share if n_src else None, np.array(tops) if n_src else None,
    )  # fmt: skip


def monitoring_instant(
    log: FlightLog, flight: int, point: str, rng: np.random.Generator
) -> tuple[FlightPhase, float]:
    """:func:`monitoring_phase` and the snapshot's instant in it, uniform over the phase: the
    time since the flight's start [s]."""
    fp = monitoring_phase(log, flight, point, rng)
    return fp, fp.start_s + fp.duration_s * float(rng.random())


def monitoring_condition_shares(
    library: MissionLibrary, conditions: list[str], points: list[str], in_flight_every: int = 1
) -> dict[str, float]:
    """Condition -> share of a mission fleet's monitoring snapshots [-], over ``conditions``:
    a ground run (:data:`GROUND_CONDITION`) per step for ``"ground_run"``, and for
    ``"in_flight"`` one every ``in_flight_every`` steps at an airborne instant of the flight in
    progress (the flight a mission with probability its flight share times its expected
    length; its airborne phases in proportion to their expected times). The mix a
    feature-selection database must have to describe the records such a monitor takes."""
    shares = dict.fromkeys(conditions, 0.0)
    weight = {"ground_run": 1.0, "in_flight": 1.0 / in_flight_every}
    if "ground_run" in points:
        shares[GROUND_CONDITION] += weight["ground_run"]
    if "in_flight" in points:
        mix = library.fleet.mission_mix
        flights = {m: mix[m] * sum(_expected_phase_seconds(library.mission(m)).values())
                   for m in mix if mix[m] > 0}  # fmt: skip
        total = sum(flights.values())
        for m, w in flights.items():
            mission = library.mission(m)
            air = {p: t for p, t in _expected_phase_seconds(mission).items()
                   if mission.phases[p].condition != GROUND_CONDITION}  # fmt: skip
            for p, t in air.items():
                c = mission.phases[p].condition
                shares[c] += weight["in_flight"] * w / total * t / sum(air.values())
    norm = sum(shares.values())
    return {c: v / norm for c, v in shares.items()}


def monitoring_phase(
    log: FlightLog, flight: int, point: str, rng: np.random.Generator
) -> FlightPhase:
    """The phase of ``flight`` where a monitoring snapshot is taken: ``"ground_run"``, the
    flight's first phase (the pre-flight ground run: a repeatable condition); ``"in_flight"``,
    an airborne phase drawn with probability proportional to its duration (a random instant in
    the air)."""
    phases = log.phases[flight]
    if point == "ground_run":
        return phases[0]
    air = [fp for fp in phases if fp.phase.condition != GROUND_CONDITION]
    if not air:
        return phases[0]
    w = np.array([fp.duration_s for fp in air])
    return air[int(rng.choice(len(air), p=w / w.sum()))]


def life_statistics(lives_fh: np.ndarray) -> dict[str, float]:
    """Mean, standard deviation, coefficient of variation and range of lives [h] (NaN: not
    reached, left out; ``n_censored`` counts them)."""
    x = np.asarray(lives_fh, float)
    ok = x[np.isfinite(x)]
    if not len(ok):
        return {"n": 0, "n_censored": int(len(x))}
    return {
        "n": int(len(ok)),
        "n_censored": int(len(x) - len(ok)),
        "mean_fh": float(ok.mean()),
        "std_fh": float(ok.std(ddof=1)) if len(ok) > 1 else math.nan,
        "cv": float(ok.std(ddof=1) / ok.mean()) if len(ok) > 1 else math.nan,
        "min_fh": float(ok.min()),
        "max_fh": float(ok.max()),
    }
