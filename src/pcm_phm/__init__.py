"""pcm-phm: condition-based maintenance of the HP hydraulic filter of helicopter PCMs.

The pipeline, one subpackage a stage: ``physics`` (simulator) → ``scenarios`` (operating
conditions, uncertainty, debris) → ``campaigns`` (databases) → ``features`` → ``detection`` →
``prognosis`` → ``evaluation`` (metrics) → ``maintenance`` (decisions) → ``report``; ``records`` reads real sensor data.

The public API (:mod:`pcm_phm.api`, one function per ``pcm-phm`` command) is exported here
lazily, so that ``import pcm_phm`` stays fast: :func:`simulate`, :func:`mission_commands`,
:func:`filter_curve`,
:func:`build_feature_selection_database`, :func:`build_testing_database`,
:func:`database_info`, :func:`rank_features`, :func:`detect`, :func:`prognose`,
:func:`assess`, :func:`validate_phme20`, :func:`run_study`, :func:`run_maintenance`, the fleet
ground station (:func:`fleet_init`, :func:`fleet_register`, :func:`fleet_ingest`,
:func:`fleet_update`, :func:`fleet_replace`, :func:`fleet_status`, :func:`fleet_plan`,
:func:`fleet_dashboard`); and the online
:class:`~pcm_phm.records.monitor.Monitor` with its :class:`AssessConfig`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from pcm_phm._version import __version__

API_FUNCTIONS = (
    "simulate",
    "mission_commands",
    "filter_curve",
    "build_feature_selection_database",
    "build_testing_database",
    "database_info",
    "rank_features",
    "detect",
    "prognose",
    "assess",
    "validate_phme20",
    "run_study",
    "run_maintenance",
    "run_fault_study",
    "fleet_init",
    "fleet_register",
    "fleet_ingest",
    "fleet_update",
    "fleet_replace",
    "fleet_status",
    "fleet_plan",
    "fleet_dashboard",
)

__all__ = ["__version__", *API_FUNCTIONS, "Monitor", "AssessConfig"]

if TYPE_CHECKING:  # pragma: no cover
    from pcm_phm.api import assess as assess
    from pcm_phm.api import build_feature_selection_database as build_feature_selection_database
    from pcm_phm.api import build_testing_database as build_testing_database
    from pcm_phm.api import database_info as database_info
    from pcm_phm.api import detect as detect
    from pcm_phm.api import filter_curve as filter_curve
    from pcm_phm.api import fleet_dashboard as fleet_dashboard
    from pcm_phm.api import fleet_ingest as fleet_ingest
    from pcm_phm.api import fleet_init as fleet_init
    from pcm_phm.api import fleet_plan as fleet_plan
    from pcm_phm.api import fleet_register as fleet_register
    from pcm_phm.api import fleet_replace as fleet_replace
    from pcm_phm.api import fleet_status as fleet_status
    from pcm_phm.api import fleet_update as fleet_update
    from pcm_phm.api import mission_commands as mission_commands
    from pcm_phm.api import prognose as prognose
    from pcm_phm.api import rank_features as rank_features
    from pcm_phm.api import run_fault_study as run_fault_study
    from pcm_phm.api import run_maintenance as run_maintenance
    from pcm_phm.api import run_study as run_study
    from pcm_phm.api import simulate as simulate
    from pcm_phm.api import validate_phme20 as validate_phme20
    from pcm_phm.records.monitor import AssessConfig as AssessConfig
    from pcm_phm.records.monitor import Monitor as Monitor


def __getattr__(name: str) -> Any:
    """Lazy exports: the :mod:`pcm_phm.api` functions, ``Monitor`` and ``AssessConfig``."""
    if name in API_FUNCTIONS:
        # lazy: the API (numpy, pandas); `import pcm_phm` imports neither (tests/test_api.py)
        from pcm_phm import api

        return getattr(api, name)
    if name in ("Monitor", "AssessConfig"):
        # lazy: the Monitor needs numpy and pandas; `import pcm_phm` imports neither
        from pcm_phm.records import monitor

        return getattr(monitor, name)
    raise AttributeError(f"module 'pcm_phm' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
