"""What a maintainer replaces: the component of a fault (:func:`component_of`), its ambiguity
group (:func:`group_of`), the sensors each feature reads and the components whose faults move a
feature without clogging (the diagnosis: :mod:`pcm_phm.pcm.diagnosis`).
"""

from __future__ import annotations

from collections.abc import Mapping

from pcm_phm.errors import InputError
from pcm_phm.features.definitions import FEATURES, feature_sensors
from pcm_phm.physics.faults import FAULT_KINDS
from pcm_phm.registry import RegistryView


def _feature_sensors() -> dict[str, tuple[str, ...]]:
    out = {}
    for name in FEATURES:
        sensors = feature_sensors(name)
        if sensors is not None:
            out[name] = sensors
    return out


FEATURE_SENSORS: Mapping[str, tuple[str, ...]] = RegistryView(_feature_sensors)
"""Feature -> the sensors it reads: every registered feature that reads sensors only
(:func:`pcm_phm.features.feature_sensors`; a feature of a simulation truth has no entry)."""


def confusers(sensors: tuple[str, ...]) -> frozenset[str]:
    """The components whose faults move a feature of ``sensors`` without clogging: its sensors
    and, with the LVDTs, the leaks that add unmeasured flow and the pump."""
    return frozenset(
        {f"sensor:{s}" for s in sensors}
        | ({"actuator", "relief_valve", "pump"} if "lvdt" in sensors else set())
    )


CONFUSERS: Mapping[str, frozenset[str]] = RegistryView(
    lambda: {f: confusers(sensors) for f, sensors in _feature_sensors().items()}
)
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
