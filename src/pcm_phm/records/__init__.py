"""Recorded sensor data: readers (CSV/Parquet, PHME20), the generic health-indicator
particle-filter assessment, the exponential baseline and the PHME20 validation."""

from __future__ import annotations

from pcm_phm.records.assess import AssessConfig, RunAssessment, assess_run, assess_runs
from pcm_phm.records.monitor import Monitor
from pcm_phm.records.readers import ColumnSpec, RecordedRun, load_phme20, read_run, read_runs

__all__ = [
    "AssessConfig",
    "ColumnSpec",
    "Monitor",
    "RecordedRun",
    "RunAssessment",
    "assess_run",
    "assess_runs",
    "load_phme20",
    "read_run",
    "read_runs",
]
