"""A simulated fleet's per-flight records, for the tests, the demo and ``bench/fleet_station.py``.

Cheap and consistent with the testing database: the reduced filter physics of
:mod:`pcm_phm.features.synthetic` (laminar cells and a turbulent loss, the theoretical viscosity
law scaled per unit, the filter-dP, orifice-flow and oil-temperature sensors with their unit
offsets and noise), the testing database's record columns, and its clogging law: a failing
unit's occlusion grows as φ_crit·(age/EoL)^γ with EoL uniform in ``eol_range_fh`` and γ in
[1, 1.6] (:func:`~pcm_phm.features.synthetic.synthetic_test_records`, whose histories train the
store's prior). Each flight of ``fh_per_flight`` gives ``windows`` records of one snapshot at its
landing (``time_fh``, the unit's flight hours) in a condition drawn by the time shares.

Every draw comes from ``SeedSequence([seed, unit index])``: a unit's records do not depend on how
many flights are asked for at a time nor on the other units.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from pcm_phm.features.synthetic import CONDITIONS, SyntheticFilter
from pcm_phm.physics.fluid import get_fluid, theoretical_viscosity_pa_s


@dataclass(frozen=True)
class SimulatedUnit:
    """One simulated helicopter's filter: its id, index (random stream), end of life [fh]
    (inf: healthy), clogging exponent γ [-] and critical occlusion [-]."""

    unit_id: str
    index: int
    eol_fh: float
    gamma: float
    phi_crit: float


def simulated_fleet(
    n_units: int,
    seed: int,
    eol_range_fh: tuple[float, float] = (1500.0, 4500.0),
    healthy_fraction: float = 0.0,
    prefix: str = "H",
) -> list[SimulatedUnit]:
    """``n_units`` units named ``H0001``... with lives drawn from ``seed``."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0]))
    eol = rng.uniform(*eol_range_fh, size=n_units)
    gamma = rng.uniform(1.0, 1.6, size=n_units)
    healthy = rng.random(n_units) < healthy_fraction
    phi_c = SyntheticFilter().phi_crit
    width = max(4, len(str(n_units)))
    return [
        SimulatedUnit(f"{prefix}{i + 1:0{width}d}", i, math.inf if healthy[i] else float(eol[i]),
                      float(gamma[i]), phi_c)
        for i in range(n_units)
    ]  # fmt: skip


def unit_records(
    unit: SimulatedUnit,
    n_flights: int,
    seed: int,
    fh_per_flight: float = 2.0,
    windows: int = 2,
    params: SyntheticFilter | None = None,
) -> pd.DataFrame:
    """The records of the unit's first ``n_flights`` flights (from a new filter at 0 fh)."""
    p = params or SyntheticFilter()
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 1, unit.index]))
    u = {
        "r0": 1.0 + p.unit_resistance_cv * rng.standard_normal(),
        "visc": 1.0 + p.unit_viscosity_cv * rng.standard_normal(),
        "gain": 1.0 + p.dp_gain_cv * rng.standard_normal(),
        "off": p.dp_offset_pa * rng.standard_normal(),
        "orif": 1.0 + p.orifice_bias_cv * rng.standard_normal(),
        "t_off": p.t_offset_c * rng.standard_normal(),
    }
    t_flight = fh_per_flight * np.arange(1, n_flights + 1)
    if math.isfinite(unit.eol_fh):
        phi = np.minimum(unit.phi_crit * (t_flight / unit.eol_fh) ** unit.gamma, 0.999)
    else:
        phi = np.zeros(n_flights)
    shares = np.array([c[1] for c in CONDITIONS])
    cond = rng.choice(len(CONDITIONS), size=n_flights, p=shares / shares.sum())
    rep = np.repeat(np.arange(n_flights), windows)
    n = rep.size
    table = np.array([c[1:] for c in CONDITIONS])
    t_oil = table[cond[rep], 1] + table[cond[rep], 2] * rng.standard_normal(n)
    q = (
        p.rated_flow_m3s
        * table[cond[rep], 3]
        * np.maximum(1.0 + p.flow_cv * rng.standard_normal(n), 0.3)
    )
    mu = theoretical_viscosity_pa_s(t_oil, p.fluid) * u["visc"]
    mu = mu * (1.0 + p.record_viscosity_cv * rng.standard_normal(n))
    dp_true = p.dp_pa(phi[rep], mu, q, u["r0"])
    dp = dp_true * u["gain"] + u["off"] + p.dp_noise_pa * rng.standard_normal(n)
    q_or = q * u["orif"] * (1.0 + p.orifice_noise_cv * rng.standard_normal(n))
    t_sens = t_oil + u["t_off"] + p.t_noise_c * rng.standard_normal(n)
    rho = get_fluid(p.fluid).density_kg_m3(t_oil)
    return pd.DataFrame({
        "unit_id": unit.unit_id, "flight_id": [f"{unit.unit_id}-{k + 1:05d}" for k in rep],
        "time_fh": t_flight[rep], "window": np.tile(np.arange(windows), n_flights),
        "condition": np.array([c[0] for c in CONDITIONS])[cond[rep]],
        "dp_hp_filter_pa": dp, "dp_orifice_pa": 0.5 * rho * (q_or / (0.62 * 3.0e-6)) ** 2,
        "q_orifice_m3s": q_or, "t_oil_c": t_sens, "occlusion": phi[rep],
        "degradation": phi[rep] / unit.phi_crit, "eol_fh": unit.eol_fh,
    })  # fmt: skip


def flight_files(
    records: pd.DataFrame, folder: str | os.PathLike[str], sizes: Sequence[int] | int = 1
) -> list[Path]:
    """Write a unit's records as files of consecutive flights (``sizes`` flights each, cycled;
    the last file takes the rest) named ``UNIT-FIRSTFLIGHT.parquet``; returns them in order."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    flights = pd.unique(records["flight_id"])
    cycle = [int(sizes)] if isinstance(sizes, int) else [int(s) for s in sizes]
    files, start, k = [], 0, 0
    while start < len(flights):
        chunk = flights[start : start + cycle[k % len(cycle)]]
        part = records[records["flight_id"].isin(chunk)]
        path = out / f"{chunk[0]}.parquet"
        part.to_parquet(path, index=False)
        files.append(path)
        start += len(chunk)
        k += 1
    return files
