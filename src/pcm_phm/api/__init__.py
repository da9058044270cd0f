"""The public Python API: one function per ``pcm-phm`` command, the CLI being a thin layer on it.

=======================================  ==================================================
function                                 command
=======================================  ==================================================
:func:`simulate`                         ``pcm-phm simulate``
:func:`mission_commands`                 ``pcm-phm mission``
:func:`filter_curve`                     ``pcm-phm filter-curve``
:func:`build_feature_selection_database` ``pcm-phm database feature-selection``
:func:`build_testing_database`           ``pcm-phm database testing``
:func:`database_info`                    ``pcm-phm database info``
:func:`rank_features`                    ``pcm-phm features rank``
:func:`detect`                           ``pcm-phm detect``
:func:`prognose`                         ``pcm-phm prognose``
:func:`assess`                           ``pcm-phm assess``
:func:`validate_phme20`                  ``pcm-phm validate phme20``
:func:`run_study`                        ``pcm-phm study``
:func:`run_maintenance`                  ``pcm-phm maintenance``
:func:`fleet_init`                       ``pcm-phm fleet init``
:func:`fleet_register`                   ``pcm-phm fleet register``
:func:`fleet_ingest`                     ``pcm-phm fleet ingest``
:func:`fleet_update`                     ``pcm-phm fleet update``
:func:`fleet_replace`                    ``pcm-phm fleet replace``
:func:`fleet_status`                     ``pcm-phm fleet status``
:func:`fleet_plan`                       ``pcm-phm fleet plan``
:func:`fleet_dashboard`                  ``pcm-phm fleet dashboard``
=======================================  ==================================================

Every function is re-exported lazily by :mod:`pcm_phm` (``pcm_phm.detect(...)``). One module
a stage: :mod:`~pcm_phm.api.simulation`, :mod:`~pcm_phm.api.databases`,
:mod:`~pcm_phm.api.fleet` (ranking, detection, prognosis), :mod:`~pcm_phm.api.records`
(recorded runs, PHME20), :mod:`~pcm_phm.api.study`, :mod:`~pcm_phm.api.maintenance` and
:mod:`~pcm_phm.api.station` (the fleet ground station). Mistakes raise
:class:`pcm_phm.errors.InputError` naming the parameter (the CLI names the flag instead).
Units are SI inside; the exceptions are stated: flight hours [fh] on the simulated fleets,
the recorded file's own time unit in :func:`assess`.
"""

from __future__ import annotations

from pcm_phm.api._common import PathLike
from pcm_phm.api.databases import (
    build_feature_selection_database,
    build_testing_database,
    database_info,
    read_database,
)
from pcm_phm.api.faults import FAULT_FILES, run_fault_study
from pcm_phm.api.fleet import (
    PROGNOSE_FIGURES,
    PROGNOSE_FILES,
    PROGNOSE_SETTINGS,
    RankingResult,
    detect,
    hazard_from_manifest,
    prognose,
    prognose_outputs,
    rank_features,
)
from pcm_phm.api.maintenance import MAINTENANCE_FILES, maintenance_outputs, run_maintenance
from pcm_phm.api.records import (
    DP_UNITS,
    AssessResult,
    ValidationResult,
    assess,
    assess_columns,
    validate_phme20,
    weak_prior_message,
)
from pcm_phm.api.simulation import (
    FilterCurve,
    filter_curve,
    mission_commands,
    simulate,
    simulation_size_bytes,
)
from pcm_phm.api.station import (
    FleetStatus,
    ReplacementPlan,
    StationInfo,
    UpdateReport,
    fleet_dashboard,
    fleet_ingest,
    fleet_init,
    fleet_plan,
    fleet_register,
    fleet_replace,
    fleet_status,
    fleet_update,
    station_info,
)
from pcm_phm.api.study import StudyResult, run_study

__all__ = [
    "DP_UNITS",
    "FAULT_FILES",
    "PROGNOSE_FIGURES",
    "PROGNOSE_FILES",
    "PROGNOSE_SETTINGS",
    "AssessResult",
    "MAINTENANCE_FILES",
    "FilterCurve",
    "FleetStatus",
    "PathLike",
    "RankingResult",
    "ReplacementPlan",
    "StationInfo",
    "StudyResult",
    "UpdateReport",
    "ValidationResult",
    "assess",
    "assess_columns",
    "build_feature_selection_database",
    "build_testing_database",
    "database_info",
    "detect",
    "filter_curve",
    "fleet_dashboard",
    "fleet_ingest",
    "fleet_init",
    "fleet_plan",
    "fleet_register",
    "fleet_replace",
    "fleet_status",
    "fleet_update",
    "hazard_from_manifest",
    "prognose",
    "prognose_outputs",
    "maintenance_outputs",
    "mission_commands",
    "rank_features",
    "read_database",
    "run_maintenance",
    "run_fault_study",
    "run_study",
    "simulate",
    "simulation_size_bytes",
    "station_info",
    "validate_phme20",
    "weak_prior_message",
]
