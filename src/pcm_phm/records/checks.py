"""Scale checks of recorded runs: time units, and levels that cannot be what the caller says.

A recorded run's numbers carry no units; the caller states them (``time_unit``, ``dp_unit``,
``failure_dp``). These checks catch the statements that the data contradict, before an answer
is given with confidence:

- :func:`time_unit_factor` converts a stated time unit to seconds and refuses a name that is
  not a time unit, or one that the time column's own header contradicts (``"Time(s)"`` read as
  minutes);
- :func:`scale_flags` compares a run with its failure ΔP and with the training runs: a run that
  starts clogged (its healthy span is already well on the way to the failure ΔP the training runs
  start far below), a failure ΔP orders of magnitude above the run's clean level (a threshold
  in Pa for data in psi), a time scale orders of magnitude off the training runs (ms against s).

Each flag is computed from the run's first ``span`` only (the Monitor's healthy baseline span),
so it is known at the end of that span, and it changes no prediction: it is reported.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from pcm_phm.errors import InputError
from pcm_phm.physics.units import UNITS
from pcm_phm.records.hi_model import HIPrior
from pcm_phm.records.readers import RecordedRun

TIME_UNITS: dict[str, float] = {u: UNITS[u][0] for u in ("us", "ms", "s", "min", "h")}
"""Time units of a recorded run's time column: seconds per unit (from
:data:`pcm_phm.physics.units.UNITS`)."""

TIME_ALIASES: dict[str, str] = {
    "µs": "us", "sec": "s", "secs": "s", "second": "s", "seconds": "s", "minute": "min",
    "minutes": "min", "mins": "min", "hr": "h", "hrs": "h", "hour": "h", "hours": "h",
    "msec": "ms", "millisecond": "ms", "milliseconds": "ms",
}  # fmt: skip
"""Other spellings of :data:`TIME_UNITS` (any case)."""

STARTS_CLOGGED_FRACTION = 0.25
"""A run starts clogged when its healthy-span level has used more than this share of the margin
from the training runs' highest clean level (their 99th percentile) to the failure ΔP [-].
Chosen on the PHME20 training runs: their clean levels are 0.3-0.6 psi under a 1.0 psi 99th
percentile and a 20 psi failure ΔP, so a start above 5.75 psi is no clean filter of theirs."""

FAILURE_SCALE_FLAG = 300.0
"""A failure ΔP this many times the run's clean level is flagged [-]: PHME20's is about 44
(20 psi over 0.45 psi), a simulated PCM filter's about 10; a failure ΔP in Pa for data in psi is
6895 times off, in kPa for psi data about 300 times."""

TIME_SCALE_FLAG = 100.0
"""A run whose median sample interval or whose healthy span is this many times off the training
runs' (either way) is flagged [-]: ms against s is 1000."""


def _canonical(unit: str) -> str | None:
    u = unit.strip()
    if u in TIME_UNITS:
        return u
    low = u.lower()
    if low in TIME_UNITS:
        return low
    return TIME_ALIASES.get(low) or TIME_ALIASES.get(u)


_HEADER_UNIT = re.compile(r"[\(\[]\s*([^\)\]]+?)\s*[\)\]]\s*$")


def header_time_unit(column: str) -> str | None:
    """The time unit a column header states, ``"Time(s)"`` → ``"s"`` (None when it states none).

    >>> header_time_unit("Time(s)"), header_time_unit("time [ms]"), header_time_unit("t")
    ('s', 'ms', None)
    """
    m = _HEADER_UNIT.search(column)
    return _canonical(m.group(1)) if m else None


def time_unit_factor(field: str, unit: object, column: str | None = None) -> tuple[str, float]:
    """(canonical name, seconds per unit) of a stated time unit; :class:`InputError` naming
    ``field`` when it is not a time unit or the header of ``column`` states another one.

    >>> time_unit_factor("time_unit", "minutes")
    ('min', 60.0)
    """
    allowed = f"a time unit: {', '.join(TIME_UNITS)} (or {', '.join(sorted(TIME_ALIASES))})"
    if not isinstance(unit, str):
        raise InputError(field, unit, allowed)
    canon = _canonical(unit)
    if canon is None:
        raise InputError(field, unit, allowed)
    stated = header_time_unit(column) if column is not None else None
    if stated is not None and stated != canon:
        raise InputError(
            field, unit,
            f"{stated!r}, the unit the time column {column!r} states (a time unit converts the "
            "times; it does not relabel them: give the file's own unit, and out_time_unit for "
            "other output units)",
        )  # fmt: skip
    return canon, TIME_UNITS[canon]


@dataclass(frozen=True)
class ScaleFlag:
    """One inconsistency between a run and what it is compared with."""

    key: str
    message: str


def _healthy(run: RecordedRun, span: float) -> np.ndarray:
    """The run's dP over its first ``span`` [run time unit] (at least its first 10 samples)."""
    n = max(int(np.searchsorted(run.time, run.time[0] + span, side="right")), 10)
    return run.dp_pa[:n]


def scale_flags(
    run: RecordedRun,
    failure_dp_pa: float,
    span: float,
    prior: HIPrior | None = None,
    train_dt: float | None = None,
) -> list[ScaleFlag]:
    """The scale flags of ``run`` (see the module docstring); ``span`` is the healthy span and
    ``train_dt`` the training runs' median sample interval, both in the run's time unit."""
    flags: list[ScaleFlag] = []
    healthy = _healthy(run, span)
    level = float(np.median(healthy)) if healthy.size else math.nan
    if level > 0 and failure_dp_pa / level >= FAILURE_SCALE_FLAG:
        flags.append(
            ScaleFlag(
                "failure_dp_scale",
                f"the failure dP is {failure_dp_pa / level:.3g} times the run's clean level "
                f"({level:.4g} Pa): is it in the unit of the data (dp_unit)?",
            )
        )
    base = None if prior is None else prior.baseline_dp_pa
    if base is not None and np.size(base) and level < failure_dp_pa:
        clean_hi = float(np.quantile(base, 0.99))
        limit = clean_hi + STARTS_CLOGGED_FRACTION * (failure_dp_pa - clean_hi)
        if level > limit:
            flags.append(
                ScaleFlag(
                    "starts_clogged",
                    f"the run starts at {level:.4g} Pa, above any clean filter of the training "
                    f"runs (their clean dP reaches {clean_hi:.4g} Pa; failure {failure_dp_pa:.4g}"
                    " Pa): the filter was not clean when the recording began, its life so far is "
                    "unknown and its RUL less certain than stated",
                )
            )
    if train_dt is not None and run.time.size > 1 and train_dt > 0:
        dt = float(np.median(np.diff(run.time)))
        ratio = dt / train_dt
        if ratio >= TIME_SCALE_FLAG or ratio <= 1.0 / TIME_SCALE_FLAG:
            flags.append(
                ScaleFlag(
                    "time_scale",
                    f"its sample interval ({dt:.4g}) is {ratio:.3g} times the training runs' "
                    f"({train_dt:.4g}): are the runs and the training runs in the same time unit?",
                )
            )
    return flags
