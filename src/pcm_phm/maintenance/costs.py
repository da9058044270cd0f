"""The maintenance cost table: every cost and duration of a filter replacement, with its source.

``costs.toml`` (beside this module) holds one entry per field of :class:`CostTable`, each with
``value``, ``unit`` and ``source`` ("estimate" where no document gives it), like the physics table
``physics/params.toml``. A replacement is one of three kinds:

- ``inspection``: planned, at an inspection (the helicopter is down anyway);
- ``check``: planned, at a daily pre-flight check (delays the first flight by the task time);
- ``unscheduled``: forced by the end of life (the ΔP indicator showing), not decided by the policy
  at an opportunity: an unplanned task with its downtime, after an in-flight clogging event.
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from pcm_phm.errors import InputError, is_number

DEFAULT_COSTS = Path(__file__).with_name("costs.toml")
REPLACEMENT_KINDS = ("inspection", "check", "unscheduled")


@dataclass(frozen=True)
class CostTable:
    """Costs and durations of a filter replacement (values of ``costs.toml``).

    Attributes
    ----------
    element_eur : float
        A new filter element [EUR].
    labour_rate_eur_per_h : float
        Maintenance labour rate [EUR/h].
    replacement_labour_h : float
        Labour of one element change [h].
    downtime_eur_per_h : float
        Cost of one hour of helicopter unavailability [EUR/h].
    check_replacement_downtime_h : float
        Downtime of a planned replacement at a pre-flight check [h].
    inspection_replacement_downtime_h : float
        Downtime of a replacement at an inspection [h].
    unscheduled_removal_eur : float
        Extra cost of an unplanned removal (logistics, call-out) [EUR].
    unscheduled_downtime_h : float
        Downtime of an unplanned removal [h].
    in_flight_event_eur : float
        Cost of an in-flight clogging event (precautionary landing, mission abort, flush) [EUR].
    units, sources : dict
        ``field -> unit`` and ``field -> source`` from the table.
    """

    element_eur: float
    labour_rate_eur_per_h: float
    replacement_labour_h: float
    downtime_eur_per_h: float
    check_replacement_downtime_h: float
    inspection_replacement_downtime_h: float
    unscheduled_removal_eur: float
    unscheduled_downtime_h: float
    in_flight_event_eur: float
    units: dict[str, str]
    sources: dict[str, str]

    def downtime_h(self, kind: str) -> float:
        """Helicopter downtime of a replacement of ``kind`` [h]."""
        return {
            "inspection": self.inspection_replacement_downtime_h,
            "check": self.check_replacement_downtime_h,
            "unscheduled": self.unscheduled_downtime_h,
        }[_kind(kind)]

    def replacement_eur(self, kind: str) -> float:
        """Cost of one replacement of ``kind`` [EUR], downtime included, event excluded.

        >>> c = load_costs()
        >>> c.replacement_eur("inspection"), c.replacement_eur("check")
        (450.0, 1950.0)
        """
        base = self.element_eur + self.labour_rate_eur_per_h * self.replacement_labour_h
        extra = self.unscheduled_removal_eur if _kind(kind) == "unscheduled" else 0.0
        return base + extra + self.downtime_eur_per_h * self.downtime_h(kind)

    def failure_eur(self) -> float:
        """Cost of an element that reaches its end of life in service [EUR]: the in-flight event
        and the unscheduled removal that follows."""
        return self.in_flight_event_eur + self.replacement_eur("unscheduled")

    def to_json(self) -> dict[str, Any]:
        """``{field: {value, unit, source}}``."""
        return {
            f.name: {
                "value": getattr(self, f.name),
                "unit": self.units[f.name],
                "source": self.sources[f.name],
            }
            for f in fields(self)
            if f.name not in ("units", "sources")
        }


def _kind(kind: str) -> str:
    if kind not in REPLACEMENT_KINDS:
        raise InputError("kind", kind, f"one of {list(REPLACEMENT_KINDS)}")
    return kind


def load_costs(path: str | os.PathLike[str] | None = None) -> CostTable:
    """The cost table of ``path`` (TOML, section ``[costs]``), default ``costs.toml``.

    Every field needs a ``value`` (a number >= 0), a ``unit`` and a ``source``.
    """
    p = DEFAULT_COSTS if path is None else Path(path)
    if not p.is_file():
        raise InputError("costs", str(path), "an existing TOML cost table")
    try:
        table = tomllib.loads(p.read_text()).get("costs")
    except tomllib.TOMLDecodeError as exc:
        raise InputError("costs", str(path), f"valid TOML ({exc})") from None
    if not isinstance(table, dict):
        raise InputError("costs", str(path), "a TOML file with a [costs] section")
    names = [f.name for f in fields(CostTable) if f.name not in ("units", "sources")]
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise InputError(f"costs.{unknown[0]}", "(unknown entry)", f"one of {names}")
    values: dict[str, float] = {}
    units: dict[str, str] = {}
    sources: dict[str, str] = {}
    for name in names:
        entry = table.get(name)
        if not isinstance(entry, dict) or not {"value", "unit", "source"} <= set(entry):
            raise InputError(f"costs.{name}", entry, "a table {value, unit, source}")
        v = entry["value"]
        if not is_number(v) or not v >= 0:
            raise InputError(f"costs.{name}", v, "a number >= 0")
        values[name], units[name], sources[name] = (
            float(v),
            str(entry["unit"]),
            str(entry["source"]),
        )
    return CostTable(**values, units=units, sources=sources)
