"""Toy plug-ins for tests/test_plugins.py, registered from outside the package (no edit in src/).

Importing this module registers:

- the detector ``toy_kth``: the fault condition holds from the ``at``-th record of a history on,
  whatever the values (so its alarms are known in advance: with the common persistence p, at
  record ``at + p - 1``);
- the feature ``toy_dp``: the filter ΔP in bar (its sensors found from its columns);
- the degradation model ``toy_countdown``: every unit fails exactly ``LIFE_FH`` after the first
  measurement the filter sees, whatever the records say (flat likelihood), so its RUL at time t
  is LIFE_FH - (t - t0), to within the prediction's step (12.5 fh: the first passage is
  interpolated inside the step where the hazard jumps from 0 to 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pcm_phm.detection import DetectorSpec, register_detector
from pcm_phm.features import FeatureSpec, register_feature
from pcm_phm.pcm import register_model
from pcm_phm.prognosis import DegradationModel

LIFE_FH = 9999.0
AT = 3


def kth_record(x, baseline, options):
    """Fault from record ``at`` on; confidence 0 before, 1 from then."""
    fault = np.arange(np.asarray(x).size) >= int(options["at"])
    return fault.astype(float), fault


register_detector(
    "toy_kth",
    DetectorSpec("toy_kth", kth_record, {"at": AT}, {"at": "record index of the fault [-]"}),
)


def _no_fit(healthy, mu_th, options):
    return {}


def _dp_bar(records, mu_th, params):
    return np.asarray(records["dp_hp_filter_pa"], dtype=float) / 1e5


register_feature(
    FeatureSpec("toy_dp", "dP_f / 1 bar", "bar", ("dp_hp_filter_pa",), _no_fit, _dp_bar)
)


@dataclass(frozen=True)
class Countdown(DegradationModel):
    """State: the time to failure tau [fh], falling by dt per step; failed (hazard 1) at tau <= 0."""

    life_fh: float = LIFE_FH

    @property
    def states(self):
        return ("time_to_failure_fh",)

    def initial(self, n, rng):
        return np.full((n, 1), self.life_fh)

    def next_state(self, x, u, dt, rng):
        return x - dt

    def output(self, x, u=None, n_records=1):
        return np.zeros(x.shape[0]), np.ones(x.shape[0])

    def log_likelihood(self, x, z, u=None):
        return np.zeros(x.shape[0])

    def event_state(self, x):
        return np.clip(x[:, 0] / self.life_fh, 0.0, 1.0)

    def hazard(self, x):
        return (x[:, 0] <= 0.0).astype(float)

    def degradation(self, x):
        return 1.0 - x[:, 0] / self.life_fh


def build_countdown(measurement, hazard_zone, phi_crit):
    """The toy model's factory: ignores what the chain fitted."""
    return Countdown()


register_model("toy_countdown", build_countdown)
