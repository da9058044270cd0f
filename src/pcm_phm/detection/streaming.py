"""The detectors of :mod:`pcm_phm.detection.detectors`, fed value by value (online monitoring).

:class:`StreamingDetector` runs the *same* registry function (``DETECTORS[name].fn``) and the
same alarm logic (:func:`~pcm_phm.detection.detectors.alarm_flags`) as the batch path
(:func:`~pcm_phm.detection.run.detect_history`), on a buffer of the trailing values the outputs
depend on, as the detector's :attr:`~pcm_phm.detection.detectors.DetectorSpec.memory` says:
``window - 1`` values for the windowed detectors (``ninety_ninety``, ``ks``), the whole prefix
for ``cusum`` (its statistic is a recursion over all values) and for a detector that declares
no memory. Feeding a sequence in
chunks of any size gives exactly the batch result (a property the tests check), and the output
for value i depends on values up to i only.

``allow`` masks the fault condition (e.g. while the values still form the healthy baseline):
a masked value is in the running window but cannot raise the alarm.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pcm_phm.detection.baseline import Baseline
from pcm_phm.detection.detectors import alarm_flags, get_detector, resolve_options
from pcm_phm.errors import InputError

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def detector_memory(name: str, options: Mapping[str, Any]) -> int | None:
    """Trailing values (besides the current one) a detector's output depends on; None = all
    (the registered spec's :attr:`~pcm_phm.detection.detectors.DetectorSpec.memory`)."""
    memory = get_detector(name).memory
    return None if memory is None else memory(options)


class StreamingDetector:
    """Online form of a registry detector against a fixed healthy ``baseline``.

    Parameters
    ----------
    baseline : Baseline
        Healthy sample the detector compares with.
    detector : str
        Name in :data:`~pcm_phm.detection.detectors.DETECTORS`.
    **options
        Detector options and the common ``persistence`` / ``latch`` (validated as in batch).
        ``reference_records`` must be 0: recentring needs the first records of a history,
        which a baseline drawn from the same record already provides.

    Examples
    --------
    >>> b = Baseline.from_samples("x", np.arange(10.0))
    >>> d = StreamingDetector(b, "ninety_ninety", window=2, persistence=1, reference_records=0)
    >>> d.update(np.array([0.0, 20.0]))[2].tolist(), d.update(np.array([20.0]))[2].tolist()
    ([False, False], [True])
    """

    def __init__(self, baseline: Baseline, detector: str = "ninety_ninety", **options: Any):
        self.spec = get_detector(detector)
        self.options = resolve_options(self.spec, options)
        if self.options.get("reference_records", 0) not in (0, "auto"):
            raise InputError(
                "reference_records", self.options["reference_records"], "0 for a streaming detector"
            )
        self.options["reference_records"] = 0
        self.baseline = baseline
        self.memory = detector_memory(self.spec.name, self.options)
        self.persistence = int(self.options["persistence"])
        self.latch = bool(self.options["latch"])
        self._values = np.zeros(0)  # trailing values (all, for memory None)
        self._faults = np.zeros(0, dtype=bool)  # trailing fault flags (persistence - 1)
        self._latched = False

    @property
    def alarmed(self) -> bool:
        """True once the (latched) alarm has been raised."""
        return self._latched

    def update(
        self, values: FloatArray, allow: BoolArray | None = None
    ) -> tuple[FloatArray, BoolArray, BoolArray]:
        """Confidence, fault condition and alarm of each new value (in order)."""
        x = np.asarray(values, dtype=float).ravel()
        m = x.size
        if m == 0:
            return np.zeros(0), np.zeros(0, dtype=bool), np.zeros(0, dtype=bool)
        buf = np.concatenate([self._values, x])
        conf_all, fault_all = self.spec.fn(buf, self.baseline, self.options)
        conf = np.asarray(conf_all, dtype=float)[-m:]
        fault = np.asarray(fault_all, dtype=bool)[-m:].copy()
        if allow is not None:
            fault &= np.asarray(allow, dtype=bool).ravel()
        keep = buf if self.memory is None else buf[max(buf.size - self.memory, 0) :]
        self._values = keep if self.memory is None or self.memory > 0 else np.zeros(0)
        fbuf = np.concatenate([self._faults, fault])
        alarm = alarm_flags(fbuf, self.persistence, latch=False)[-m:]
        if self.latch:
            alarm = np.maximum.accumulate(alarm | self._latched)
            self._latched = bool(alarm[-1])
        self._faults = fbuf[max(fbuf.size - (self.persistence - 1), 0) :]
        if self.persistence <= 1:
            self._faults = np.zeros(0, dtype=bool)
        return conf, fault, alarm
