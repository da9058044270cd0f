"""What a maintainer replaces: the component of a fault (:func:`component_of`), its ambiguity
group (:func:`group_of`), the sensors each feature reads and the components whose faults move a
feature without clogging (the diagnosis: :mod:`pcm_phm.pcm.diagnosis`).
"""

from __future__ import annotations

from pcm_phm.errors import InputError

FEATURE_SENSORS = {
    "F_co": ("dp_hp_filter", "dp_orifice", "oil_temperature"),
    "F_AS": ("dp_hp_filter", "lvdt", "oil_temperature"),
    "F_AS_leak": ("dp_hp_filter", "lvdt", "oil_temperature", "supply_pressure"),
    "dp_raw": ("dp_hp_filter",),
    "dp_over_q": ("dp_hp_filter", "dp_orifice"),
    "resistance_co": ("dp_hp_filter", "dp_orifice", "oil_temperature"),
    "dp_corrected": ("dp_hp_filter", "dp_orifice", "oil_temperature"),
}
"""Feature -> the sensors it reads (:mod:`pcm_phm.features.definitions`)."""
CONFUSERS = {
    f: frozenset(
        {f"sensor:{s}" for s in sensors}
        | ({"actuator", "relief_valve", "pump"} if "lvdt" in sensors else set())
    )
    for f, sensors in FEATURE_SENSORS.items()
}
"""Feature -> the components whose faults move it without clogging: its sensors and, for the
LVDT-flow features, the leaks that add unmeasured flow and the pump (the fault study's false-alarm
matrix: F_AS alarms under servovalve and relief-seat leaks and a compensator drift)."""
ISOLATION_GROUPS = {"actuator": "internal_leak", "relief_valve": "internal_leak"}
"""Component -> its structural ambiguity group (the rest are their own group). A servovalve's
internal leak and a relief-valve seat leak are both a supply -> return conductance downstream of
the orifice: the servovalve's is laminar by its law, and the seat's small leakage area gives a
flow number far below the valve's critical one, where the orifice law ``Cd A sqrt(2 dp/rho)``
with ``Cd ∝ lambda`` is laminar too (``Q ∝ A D_h dp / mu``). No measured pressure or flow
tells them apart; only the seat's departure from the laminar limit at its largest leaks does
(the training classes' mean directions differ by 0.03 in their viscosity share)."""


def group_of(component: str) -> str:
    """The ambiguity group of an isolated ``component`` (:data:`ISOLATION_GROUPS`)."""
    return ISOLATION_GROUPS.get(component, component)


def component_of(fault: str, clogging: bool = False) -> str:
    """The component a maintainer replaces for ``fault`` (``KIND[:WHERE]:SEVERITY`` or
    ``"none"``): ``"filter"`` for a clogging history without another fault, ``"healthy"`` for
    neither, ``"sensor:<place>"`` (all LVDTs are ``"sensor:lvdt"``), else the kind's component
    (:data:`pcm_phm.physics.faults.FAULT_KINDS`)."""
    from pcm_phm.physics.faults import FAULT_KINDS

    if fault == "none":
        return "filter" if clogging else "healthy"
    kind, _, rest = fault.partition(":")
    if kind not in FAULT_KINDS:
        raise InputError(
            "fault", fault, f"'none' or KIND[:WHERE]:SEVERITY of {sorted(FAULT_KINDS)}"
        )
    if kind.startswith("sensor_"):
        place = rest.partition(":")[0]
        return "sensor:lvdt" if place.startswith("lvdt_") else f"sensor:{place}"
    comp = FAULT_KINDS[kind].component
    return "pump" if comp == "pump" else comp


def _mode(fault: str, clogging: bool) -> str:
    """``component/kind``: the classifier's class (one Gaussian per fault kind of a component:
    a ΔP sensor's bias, gain and drift have different signatures)."""
    kind = "clogging" if fault == "none" else fault.partition(":")[0]
    return f"{component_of(fault, clogging)}/{kind}"
