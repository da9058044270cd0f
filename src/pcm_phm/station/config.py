"""The settings of a ground-station store, fixed when the store is created (``fleet init``).

Everything that decides a unit's rows lives in one frozen :class:`StationConfig`, saved in the
store (SQLite ``meta``) beside the prior it was learnt with, so that every later ``update`` (and
a from-scratch replay) runs the same monitor. Times are the unit's flight hours [fh]; pressures
[Pa] inside.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from pcm_phm.errors import InputError, is_integer, is_number
from pcm_phm.records.monitor import POPULATION_WEIGHT, AssessConfig

DP_REFERENCES = ("rated", "raw")
"""How a testing-database record's filter dP becomes the monitored dP: ``rated`` refers it to
rated flow and the reference temperature by the laminar law (dP ∝ μ·Q), ``raw`` takes it as it
is. A recording-format file's dP is always taken as it is."""

REFERENCE_TEMPERATURE_C = 40.0
"""The filter's indicator setting (70 psid) is defined at rated flow and 40 degC
(:func:`pcm_phm.physics.hp_filter.critical_occlusion`) [degC]."""


@dataclass(frozen=True)
class StationConfig:
    """Settings of a store (units in brackets; times are the units' flight hours).

    Attributes
    ----------
    failure_dp_pa : float
        Failure threshold on the monitored filter dP [Pa] (70 psid for the PCM's HP filter,
        on the dP referred to rated flow and 40 degC).
    dp_reference : str
        ``"rated"`` or ``"raw"`` (:data:`DP_REFERENCES`).
    rated_flow_m3s : float
        Rated flow of the filter [m^3/s] (the reference of ``"rated"``).
    fluid : str
        Fluid of the theoretical viscosity law μ_th(T) used by ``"rated"``.
    block_fh : float
        Block length of the monitor [fh] (default 25 fh, the testing database's snapshot step
        until the 6000 fh calibration doubled it to 50 fh; a setting for recorded fleets, kept).
    particles : int
        Particles of each unit's filter [-].
    seed : int
        Master seed; each element's filter draws from its own stream (unit, element).
    population_weight : float
        Weight of the training runs' similarity posterior in the pooled RUL [-].
    horizon_factor : float
        Longest look-ahead as a multiple of the longest training life [-].
    risk : float
        Risk threshold p of the condition-based decision [-] (and of ``replace_before``:
        time + the RUL's 5th percentile, p = 0.05).
    margin_fh : float
        Margin m added to every look-ahead of the decision [fh].
    fh_per_day : float
        Flight hours between pre-flight checks [fh] (the look-ahead of "replace now").
    inspection_interval_fh : float
        Flight hours between inspections [fh] (the look-ahead of "replace at the inspection").
    time_col, dp_col, p_up_col, p_down_col, flow_col, temperature_col : str or None
        Columns of a recording-format file (the recording columns ``assess`` reads).
    dp_unit : str
        Unit of a recording-format file's pressure columns (and of ``--failure-dp`` at init).
    time_unit : str
        Unit of a recording-format file's time column (converted to hours).
    """

    failure_dp_pa: float
    dp_reference: str = "rated"
    rated_flow_m3s: float = 2.5e-4
    fluid: str = "MIL-PRF-5606"
    block_fh: float = 25.0
    particles: int = 500
    seed: int = 0
    population_weight: float = POPULATION_WEIGHT
    horizon_factor: float = 3.0
    risk: float = 0.05
    margin_fh: float = 25.0
    fh_per_day: float = 2.0
    inspection_interval_fh: float = 100.0
    time_col: str = "time_fh"
    dp_col: str | None = "dp"
    p_up_col: str | None = None
    p_down_col: str | None = None
    flow_col: str | None = None
    temperature_col: str | None = None
    dp_unit: str = "pa"
    time_unit: str = "h"

    def __post_init__(self) -> None:
        positive = ("failure_dp_pa", "rated_flow_m3s", "block_fh", "horizon_factor")
        for name in (*positive, "fh_per_day", "inspection_interval_fh"):
            v = getattr(self, name)
            if not is_number(v) or not (math.isfinite(v) and v > 0):
                raise InputError(name, v, "a positive number")
        if self.dp_reference not in DP_REFERENCES:
            raise InputError("dp_reference", self.dp_reference, f"one of {list(DP_REFERENCES)}")
        if not is_integer(self.particles) or self.particles < 2:
            raise InputError("particles", self.particles, "an integer >= 2")
        if not is_integer(self.seed) or self.seed < 0:
            raise InputError("seed", self.seed, "an integer >= 0")
        if not is_number(self.risk) or not 0.0 < self.risk < 1.0:
            raise InputError("risk", self.risk, "a probability in (0, 1)")
        if not is_number(self.margin_fh) or not self.margin_fh >= 0:
            raise InputError("margin_fh", self.margin_fh, "a number of flight hours >= 0")
        if not self.horizon_factor > 1.0:
            raise InputError("horizon_factor", self.horizon_factor, "a number > 1")
        self.assess_config()  # the monitor's own checks (population weight...)

    def assess_config(self, seed: int | None = None) -> AssessConfig:
        """The :class:`~pcm_phm.records.monitor.AssessConfig` of a unit's monitor: one row a
        block, ``seed`` the element's own (default: the master seed)."""
        return AssessConfig(
            block_dt=float(self.block_fh),
            predict_every=float(self.block_fh),
            n_particles=int(self.particles),
            seed=int(self.seed if seed is None else seed),
            population_weight=float(self.population_weight),
            horizon_factor=float(self.horizon_factor),
        )

    def to_json(self) -> str:
        """The settings as JSON (what the store keeps)."""
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> StationConfig:
        """The settings a store keeps (unknown keys refused: a store of another version)."""
        data: dict[str, Any] = json.loads(text)
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise InputError("store", unknown, "settings of this pcm-phm version")
        return cls(**data)
