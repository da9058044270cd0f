"""Sensor plausibility: the records whose reading is missing, outside the sensor's calibrated
range or stuck (:func:`implausible_records`; used by :class:`pcm_phm.pcm.diagnosis.Diagnoser`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

STUCK_RECORDS = 4
"""A sensor reading repeated exactly over this many records is stuck (2 snapshots: the window
mean of a live sensor with its noise never repeats to the last digit)."""
SENSOR_COLUMNS = {
    "dp_hp_filter": ("dp_hp_filter_pa",),
    "dp_orifice": ("dp_orifice_pa", "q_orifice_m3s"),
    "oil_temperature": ("t_oil_c",),
    "supply_pressure": ("p_supply_pa",),
    "lvdt": ("q_actuators_lvdt_m3s",),
}
"""Sensor -> the record columns it feeds (the LVDTs reach the records through their flow)."""
_RANGE_SPEC = {  # record column -> params.toml sensor whose calibrated range bounds it
    "dp_hp_filter_pa": "dp_hp_filter",
    "dp_orifice_pa": "dp_orifice",
    "p_supply_pa": "supply_pressure",
    "t_oil_c": "oil_temperature",
}


def implausible_records(records: pd.DataFrame) -> dict[str, np.ndarray]:
    """Sensor -> mask of the records where its reading is missing (NaN), outside the sensor's
    calibrated range (``params.toml`` [sensors]) or stuck (the same value over
    :data:`STUCK_RECORDS` consecutive records of a history)."""
    from pcm_phm.physics.faults import sensor_spec
    from pcm_phm.physics.params import default_params

    params = default_params()
    hist = records["history_id"].to_numpy()
    order = np.lexsort((records["time_fh"].to_numpy(float), hist))
    back = np.argsort(order)
    out = {}
    for sensor, cols in SENSOR_COLUMNS.items():
        bad = np.zeros(len(records), dtype=bool)
        for col in cols:
            if col not in records.columns:
                continue
            v = records[col].to_numpy(float)
            bad |= ~np.isfinite(v)
            if col in _RANGE_SPEC:
                spec = sensor_spec(params, _RANGE_SPEC[col])
                bad |= (v < spec.range_lo) | (v > spec.range_hi)
            bad |= _stuck(v[order], hist[order], STUCK_RECORDS)[back]
        out[sensor] = bad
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
