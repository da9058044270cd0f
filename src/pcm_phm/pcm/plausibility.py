"""Sensor plausibility: the records whose reading is missing, outside the sensor's calibrated
range or stuck (:func:`implausible_records`; used by :class:`pcm_phm.pcm.diagnosis.Diagnoser`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from pcm_phm.physics.params import default_params
from pcm_phm.physics.sensor_registry import SENSORS
from pcm_phm.registry import RegistryView

STUCK_RECORDS = 4
"""A sensor reading repeated exactly over this many records is stuck (2 snapshots: the window
mean of a live sensor with its noise never repeats to the last digit)."""
SENSOR_COLUMNS: Mapping[str, tuple[str, ...]] = RegistryView(
    lambda: {s.name: s.record_columns for s in SENSORS.values() if s.record_columns}
)
"""Sensor -> the record columns it feeds (the LVDTs reach the records through their flow): the
sensor registry's :attr:`~pcm_phm.physics.sensor_registry.SensorInfo.record_columns`."""


def implausible_records(records: pd.DataFrame) -> dict[str, np.ndarray]:
    """Sensor -> mask of the records where its reading is missing (NaN), outside the sensor's
    calibrated range (``params.toml`` [sensors]; the registry's ``range_columns``) or stuck (the same value over
    :data:`STUCK_RECORDS` consecutive records of a history)."""
    params = default_params()
    hist = records["history_id"].to_numpy()
    order = np.lexsort((records["time_fh"].to_numpy(float), hist))
    back = np.argsort(order)
    out = {}
    for sensor in SENSORS.values():
        if not sensor.record_columns:
            continue
        spec = sensor.specification(params)
        bad = np.zeros(len(records), dtype=bool)
        for col in sensor.record_columns:
            if col not in records.columns:
                continue
            v = records[col].to_numpy(float)
            bad |= ~np.isfinite(v)
            if col in sensor.range_columns and spec is not None:
                bad |= (v < spec.range_lo) | (v > spec.range_hi)
            bad |= _stuck(v[order], hist[order], STUCK_RECORDS)[back]
        out[sensor.name] = bad
    return out


def _stuck(v: np.ndarray, hist: np.ndarray, n: int) -> np.ndarray:
    """Records (sorted by history and time) that complete or continue a run of ``n`` equal
    readings: a record is flagged from the ``n``-th equal reading on, when the run can be seen
    (the run's first records are not flagged after the fact)."""
    out = np.zeros(len(v), dtype=bool)
    same = (v[1:] == v[:-1]) & (hist[1:] == hist[:-1])
    run = 0
    for i, s in enumerate(same, start=1):
        run = run + 1 if s else 0
        out[i] = run >= n - 1
    return out
