"""One filter element's online monitor, persisted between updates: its state, its advance, its
status.

An element (a unit's filter from its installation to its removal) is watched by one
:class:`~pcm_phm.records.monitor.Monitor` with the store's prior, fed the element's samples in
time order. The monitor is chunk-invariant (feeding samples in any chunking gives the same rows,
``tests/test_records_monitor.py``), so feeding each update's new samples to the persisted
monitor gives, to the last digit, the rows of one run over all of them (``tests/test_station*.py``).

Its state is bounded: after each advance the station keeps the new rows, blocks and the last
RUL distribution's quantiles, then the monitor forgets them
(:meth:`~pcm_phm.records.monitor.Monitor.forget_history`); what remains is the particle filter,
the similarity posterior, the detector's window and the open block. It is pickled
(:class:`StateCodec`) with the store's prior and the similarity grid left out by reference.
Samples before the monitor's :attr:`~pcm_phm.records.monitor.Monitor.quiet_until` would only
join its open block: an update holds them back (the state untouched) until a sample closes it.

The status is the policy of the maintenance study (:mod:`pcm_phm.maintenance.policies`,
condition-based at risk p) applied now: with F the predicted CDF of the end of life and a the
latest sample's time, replace now when P(EoL ≤ a + Δ + m | EoL > a) > p (Δ the flight hours to
the next pre-flight check, m the margin), replace at the next inspection when
P(EoL ≤ a + X + m | EoL > a) > p (X the inspection interval); ``replace_before`` = t + the RUL's
5th percentile (the rule of ``assess``).
"""

from __future__ import annotations

import hashlib
import io
import math
import pickle
import types
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from pcm_phm.prognosis.rul import RULDistribution
from pcm_phm.records.hi_model import HIPrior
from pcm_phm.records.monitor import Monitor, population_filter
from pcm_phm.station.config import StationConfig

FloatArray = NDArray[np.float64]

EOL_LEVELS = np.concatenate([[0.0, 0.1, 0.2, 0.5], np.arange(1.0, 100.0, 1.0), [99.5, 100.0]])
"""Percent levels of the end-of-life quantiles a status keeps (fine near 0: risks of 0.1 %)."""

DECISIONS = (
    "replace_now", "replace_at_inspection", "monitor", "no_alarm", "baseline", "no_data",
)  # fmt: skip
"""A status' decision: replace before the next flight; at the next inspection; alarm raised,
risk below p; no alarm; the healthy baseline is still being learnt; no block yet."""


def element_seed(seed: int, unit_id: str, element: int) -> int:
    """The random stream of one element's filter: from the master seed, unit and element.

    >>> element_seed(0, "F-HABC", 0) == element_seed(0, "F-HABC", 0) != element_seed(0, "F-HABC", 1)
    True
    """
    digest = hashlib.sha256(f"{int(seed)}\x00{unit_id}\x00{int(element)}".encode()).hexdigest()
    return int(digest[:15], 16)


def new_monitor(config: StationConfig, prior: HIPrior, unit_id: str, element: int) -> Monitor:
    """A fresh monitor for a new element (its distributions kept: the status reads the last)."""
    cfg = config.assess_config(element_seed(config.seed, unit_id, element))
    return Monitor(config.failure_dp_pa, prior, cfg, keep_distributions=True)


class _Pickler(pickle.Pickler):
    def __init__(self, file: io.BytesIO, codec: StateCodec) -> None:
        super().__init__(file, protocol=5)
        self._codec = codec

    def persistent_id(self, obj: Any) -> str | None:  # noqa: D102 - pickle's hook
        return self._codec.key_of(obj)


class _Unpickler(pickle.Unpickler):
    def __init__(self, file: io.BytesIO, codec: StateCodec) -> None:
        super().__init__(file)
        self._codec = codec

    def persistent_load(self, pid: Any) -> Any:  # noqa: D102 - pickle's hook
        return self._codec.shared[str(pid)]


class StateCodec:
    """Monitor <-> bytes (a pickle), the store's shared objects left out by name: the prior
    and its templates, the similarity grid of (template, speed) pairs and its level function
    (a closure over the templates), the same for every element (read-only; shared by the
    monitors loaded in one process)."""

    def __init__(self, prior: HIPrior) -> None:
        sim = population_filter(prior, 0.0, 1.0)
        k, speed = np.array(sim._k), np.array(sim._speed)
        for a in (k, speed):
            a.flags.writeable = False
        self._level = sim._level
        self.shared: dict[str, Any] = {
            "prior": prior, "templates": prior.templates, "sim_k": k, "sim_speed": speed,
            "sim_level": self._level,
        }  # fmt: skip
        self._ids = {
            id(prior): "prior",
            id(prior.templates): "templates",
            id(self._level): "sim_level",
        }
        self._arrays = (("sim_k", k), ("sim_speed", speed))

    def key_of(self, obj: Any) -> str | None:
        """The shared name of ``obj`` (by identity, or by content for the grid and the level
        function), else None."""
        key = self._ids.get(id(obj))
        if key is not None:
            return key
        if type(obj) is np.ndarray:
            for name, ref in self._arrays:
                if obj.shape == ref.shape and obj.dtype == ref.dtype and np.array_equal(obj, ref):
                    return name
        elif type(obj) is types.FunctionType and obj.__code__ is self._level.__code__:
            cells = obj.__closure__ or ()
            if all(a.cell_contents is b.cell_contents
                   for a, b in zip(cells, self._level.__closure__ or (), strict=True)):  # fmt: skip
                return "sim_level"
        return None

    def dumps(self, monitor: Monitor) -> bytes:
        """The monitor's state as bytes."""
        buf = io.BytesIO()
        _Pickler(buf, self).dump(monitor)
        return buf.getvalue()

    def loads(self, blob: bytes) -> Monitor:
        """The monitor saved by :meth:`dumps`."""
        monitor = _Unpickler(io.BytesIO(blob), self).load()
        assert isinstance(monitor, Monitor)
        return monitor


@dataclass(frozen=True)
class Advance:
    """What one advance of an element produced: its new rows and blocks, its last prediction."""

    rows: pd.DataFrame
    blocks: pd.DataFrame
    last_distribution: RULDistribution | None


def advance(monitor: Monitor, samples: pd.DataFrame, blocks_until: float) -> Advance:
    """Feed ``samples`` (the station's sample columns, in time order) to ``monitor``; return the
    new rows, the blocks stamped after ``blocks_until`` (their mean dP and filtered dP [Pa]) and
    the last row's RUL distribution; then the monitor forgets its history (bounded state)."""
    t = samples["station_time_fh"].to_numpy(dtype=float)
    z = samples["station_dp_pa"].to_numpy(dtype=float)
    flow = samples["station_flow"].to_numpy(float) if "station_flow" in samples else None
    temp = (
        samples["station_temperature_c"].to_numpy(float)
        if "station_temperature_c" in samples
        else None
    )
    rows = monitor.update(t, z, flow, temp) if t.size else monitor.rows.iloc[:0]
    dists = monitor.distributions
    last = dists[-1] if len(rows) and dists else None
    b = monitor.blocks
    hi = monitor.hi_estimate_pa
    new = b.time > blocks_until
    blocks = pd.DataFrame({"time": b.time[new], "dp_pa": b.dp_pa[new], "hi_pa": hi[new]})
    monitor.forget_history(0)
    return Advance(rows.reset_index(drop=True), blocks, last)


def eol_quantiles(dist: RULDistribution) -> FloatArray:
    """Times of the end of life at :data:`EOL_LEVELS` [fh] (the clipped distribution's)."""
    return np.asarray(dist.t_prediction + dist.percentile(EOL_LEVELS), dtype=float)


def eol_cdf(quantiles: FloatArray, t: Any) -> Any:
    """P(EoL ≤ t) [-] from the quantile table (linear between its points, right-continuous).

    >>> q = np.interp(EOL_LEVELS, [0.0, 100.0], [100.0, 200.0])
    >>> float(eol_cdf(q, 150.0)), float(eol_cdf(q, 99.0)), float(eol_cdf(q, 250.0))
    (0.5, 0.0, 1.0)
    """
    q = np.asarray(quantiles, dtype=float)
    levels = EOL_LEVELS / 100.0
    uq, last = np.unique(q[::-1], return_index=True)  # per distinct time, its highest level
    lv = levels[::-1][last]
    return np.interp(np.asarray(t, dtype=float), uq, lv, left=0.0, right=1.0)


def conditional_risk(quantiles: FloatArray, now: float, until: float) -> float:
    """P(EoL ≤ until | EoL > now) [-] (1 when the end of life is certainly past by now)."""
    f0 = float(eol_cdf(quantiles, now))
    f1 = float(eol_cdf(quantiles, until))
    return 1.0 if f0 >= 1.0 else max(0.0, (f1 - f0) / (1.0 - f0))


def status_of(
    times: tuple[float, float] | None,
    last_row: dict[str, Any] | None,
    quantiles: FloatArray | None,
    data_until: float,
    config: StationConfig,
) -> dict[str, Any]:
    """A unit's status from its current element's (detection time, failed time) [fh], last
    row and end-of-life quantiles, seen from its latest sample ``data_until`` [fh]."""
    nan = math.nan
    out: dict[str, Any] = {
        "time_fh": nan, "data_until_fh": data_until, "alarm": False, "confidence": nan,
        "rul_mean_fh": nan, "rul_median_fh": nan, "rul_p05_fh": nan, "rul_p95_fh": nan,
        "rul_censored_fraction": nan, "replace_before_fh": nan, "risk_next_check": nan,
        "risk_next_inspection": nan, "decision": "no_data", "detection_time_fh": nan,
        "failed_time_fh": nan, "eol_quantiles_fh": None,
    }  # fmt: skip
    if times is None or last_row is None:
        return out
    detection, failed = (float(v) for v in times)
    out.update(
        time_fh=float(last_row["time"]), alarm=bool(last_row["alarm"]),
        confidence=float(last_row["confidence"]), rul_mean_fh=float(last_row["rul_mean"]),
        rul_median_fh=float(last_row["rul_median"]), rul_p05_fh=float(last_row["rul_p05"]),
        rul_p95_fh=float(last_row["rul_p95"]),
        rul_censored_fraction=float(last_row["rul_censored"]),
        replace_before_fh=float(last_row["time"]) + float(last_row["rul_p05"]),
        detection_time_fh=detection, failed_time_fh=failed,
    )  # fmt: skip
    if math.isfinite(failed):
        out["decision"] = "replace_now"
        out["risk_next_check"] = out["risk_next_inspection"] = 1.0
    elif quantiles is not None and math.isfinite(out["rul_median_fh"]):
        m = config.margin_fh
        rc = conditional_risk(quantiles, data_until, data_until + config.fh_per_day + m)
        ri = conditional_risk(quantiles, data_until, data_until + config.inspection_interval_fh + m)
        out.update(risk_next_check=rc, risk_next_inspection=ri)
        out["decision"] = (
            "replace_now" if rc > config.risk
            else "replace_at_inspection" if ri > config.risk else "monitor"
        )  # fmt: skip
    elif out["alarm"]:
        out["decision"] = "monitor"
    else:
        out["decision"] = "no_alarm" if math.isfinite(out["confidence"]) else "baseline"
    if quantiles is not None:
        out["eol_quantiles_fh"] = quantiles
    return out
