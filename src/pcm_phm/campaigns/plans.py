"""The two simulation databases as plans of independent, seeded tasks (the paper §5 and the
design basis, docs/references.md).

* :func:`feature_selection_plan`: occlusion from 0 to complete jamming in ``levels`` fixed
  steps; ``per_level`` simulations per level split across the operating conditions in
  proportion to their share of operating time (largest-remainder rounding); each simulation
  is a different plausible PCM (all parameters, property laws and operating point perturbed)
  and gives ``windows`` records.
* :func:`testing_plan`: run-to-failure histories in flight hours. One history is one PCM (its
  parameters, true fluid law, sensor offsets and wear coefficient drawn once); every hour of
  operation is spent in a condition drawn with the shares; the captured debris (Archard) makes
  the occlusion grow; a snapshot is simulated every ``step_fh`` from a new filter until past
  the hazard band. Healthy histories have no debris growth (for false-alarm rates) and run
  ``min(max_fh, 1.3 x the design life)`` (7800 fh), longer than a failing one; the optional
  ``healthy_max_fh`` shortens them (a cheaper false-alarm fleet, whose rate is then per
  ``healthy_max_fh`` of service rather than per filter life).

Every draw comes from ``numpy.random.SeedSequence(master_seed, spawn_key=(kind, index))``,
so records do not depend on the executor or the number of workers.

The code lives in :mod:`~pcm_phm.campaigns.designs` (the three plans),
:mod:`~pcm_phm.campaigns.plan_config` (kinds, defaults, tables and checks),
:mod:`~pcm_phm.campaigns.tasks` (:class:`Plan`, :class:`Task` and running a task),
:mod:`~pcm_phm.campaigns.trajectories` (a unit's degradation path) and
:mod:`~pcm_phm.campaigns.calibration` (fleet calibration); this module re-exports them.
"""

from __future__ import annotations

from pcm_phm.campaigns.calibration import (
    CRITICAL_SPREAD_SEED,
    CRITICAL_SPREAD_UNITS,
    NOMINAL_PHASE_SNAPSHOTS,
    NOMINAL_RATE_SEED,
    NOMINAL_SNAPSHOTS,
    critical_degradation_spread,
    unit_critical_occlusion,
)
from pcm_phm.campaigns.designs import (
    condition_counts,
    condition_floor,
    fault_plan,
    feature_selection_plan,
    testing_plan,
)
from pcm_phm.campaigns.plan_config import (
    DEBRIS_SOURCES,
    FAULT_DEFAULTS,
    FS_DEFAULTS,
    KIND_FAULT,
    KIND_FS,
    KIND_TEST,
    MISSION_MAX_FH,
    MONITORING_POINTS,
    TEST_DEFAULTS,
    USAGES,
)
from pcm_phm.campaigns.tasks import Plan, Task, plan_summary
from pcm_phm.campaigns.trajectories import (
    _unit,
    history_life,
    history_trajectory,
    mission_trajectory,
)

__all__ = [
    "CRITICAL_SPREAD_SEED",
    "CRITICAL_SPREAD_UNITS",
    "DEBRIS_SOURCES",
    "FAULT_DEFAULTS",
    "FS_DEFAULTS",
    "KIND_FAULT",
    "KIND_FS",
    "KIND_TEST",
    "MISSION_MAX_FH",
    "MONITORING_POINTS",
    "NOMINAL_PHASE_SNAPSHOTS",
    "NOMINAL_RATE_SEED",
    "NOMINAL_SNAPSHOTS",
    "TEST_DEFAULTS",
    "USAGES",
    "Plan",
    "Task",
    "_unit",  # a unit's draws, as its history task makes them (tests/test_usage.py)
    "condition_counts",
    "condition_floor",
    "critical_degradation_spread",
    "fault_plan",
    "feature_selection_plan",
    "history_life",
    "history_trajectory",
    "mission_trajectory",
    "plan_summary",
    "testing_plan",
    "unit_critical_occlusion",
]
