"""The sensors by name: what each one reads into the simulation's table and the databases.

A :class:`SensorInfo` links a sensor's name (the diagnosis's ``sensor:<name>`` component) to its
specification in the parameter table (``params.toml`` ``[sensors]``, the :class:`SensorParams`
field ``spec``), the unit of its signal, the columns of :func:`pcm_phm.simulate`'s table it
reads into, the database record columns it feeds (window means, and what is derived from them:
the orifice's ΔP gives the virtual flow ``q_orifice_m3s``, the LVDTs the actuator flow) and
those its calibrated range bounds. The feature side reads it: a feature's sensors
(:func:`pcm_phm.features.feature_sensors`), the sensor plausibility checks and the diagnosis
(:mod:`pcm_phm.pcm.plausibility`, :mod:`pcm_phm.pcm.components`).

The simulator's own column order (``pcm_phm.simulation.SENSOR_COLUMNS``) is not this registry's:
a column's position there seeds its faults' random stream, so it only ever grows at its end.
"""

from __future__ import annotations

from dataclasses import dataclass

from pcm_phm.errors import InputError
from pcm_phm.physics.params import PCMParams, SensorSpec
from pcm_phm.registry import Registry


@dataclass(frozen=True)
class SensorInfo:
    """One sensor of the PCM.

    Attributes
    ----------
    name : str
        Registry name; the diagnosis isolates ``sensor:<name>``.
    unit : str
        Unit of its signal (``"Pa"``, ``"degC"``, ``"m"``).
    spec : str or None
        The :class:`~pcm_phm.physics.params.SensorParams` field of its specification (range,
        accuracy, noise, ...); None for a sensor the parameter table does not hold.
    columns : tuple of str
        Columns of :func:`pcm_phm.simulate`'s sensor table it reads into (one per place).
    record_columns : tuple of str
        Database record columns it feeds (a missing, out-of-range or stuck one is an implausible
        reading of this sensor).
    range_columns : tuple of str
        The record columns its calibrated range ``[range_lo, range_hi]`` bounds.
    places : tuple of str
        Fault places (``sensor_bias:<place>:...``, :mod:`pcm_phm.physics.faults`), one per
        column; default the name.
    """

    name: str
    unit: str
    spec: str | None
    columns: tuple[str, ...]
    record_columns: tuple[str, ...] = ()
    range_columns: tuple[str, ...] = ()
    places: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not set(self.range_columns) <= set(self.record_columns):
            raise InputError("range_columns", self.range_columns, "some of the record_columns")
        if self.places and len(self.places) != len(self.columns):
            raise InputError("places", self.places, "one place per column")

    def specification(self, params: PCMParams) -> SensorSpec | None:
        """Its :class:`~pcm_phm.physics.params.SensorSpec` in ``params`` (None without one)."""
        return None if self.spec is None else getattr(params.sensors, self.spec)


SENSORS: Registry[SensorInfo] = Registry("sensor", "sensors")
"""The sensors by name, in registration order (:func:`register_sensor`)."""


def register_sensor(info: SensorInfo) -> SensorInfo:
    """Add the sensor ``info`` (replacing one of the same name) and return it."""
    if not isinstance(info, SensorInfo):
        raise InputError("info", info, "a SensorInfo")
    return SENSORS.register(info.name, info)


def get_sensor(name: str) -> SensorInfo:
    """The sensor ``name``; :class:`~pcm_phm.errors.InputError` (``sensor``) for another name."""
    return SENSORS.resolve(name)


def sensors_of_columns(columns: tuple[str, ...]) -> tuple[str, ...] | None:
    """The sensors that feed the record ``columns``, in registration order; None when a column
    comes from no sensor (a simulation truth: no sensor validation can vouch for it)."""
    fed = {c: s.name for s in SENSORS.values() for c in s.record_columns}
    if any(c not in fed for c in columns):
        return None
    wanted = {fed[c] for c in columns}
    return tuple(name for name in SENSORS if name in wanted)


for _info in (
    SensorInfo(
        "dp_hp_filter", "Pa", "dp_hp_filter", ("dp_hp_filter_pa",), ("dp_hp_filter_pa",),
        ("dp_hp_filter_pa",),
    ),
    SensorInfo(
        "dp_orifice", "Pa", "dp_orifice", ("dp_orifice_pa",), ("dp_orifice_pa", "q_orifice_m3s"),
        ("dp_orifice_pa",),
    ),
    SensorInfo("oil_temperature", "degC", "oil_temperature", ("t_oil_c",), ("t_oil_c",),
               ("t_oil_c",)),
    SensorInfo("supply_pressure", "Pa", "supply_pressure", ("p_supply_pa",), ("p_supply_pa",),
               ("p_supply_pa",)),
    SensorInfo(
        "lvdt", "m", "lvdt", ("x_mra1_m", "x_mra2_m", "x_mra3_m", "x_tra_m"),
        ("q_actuators_lvdt_m3s",),
        places=("lvdt_mra1", "lvdt_mra2", "lvdt_mra3", "lvdt_tra"),
    ),
    SensorInfo("reservoir_level", "m^3", "reservoir_level", ("reservoir_level_m3",)),
):  # fmt: skip
    register_sensor(_info)
