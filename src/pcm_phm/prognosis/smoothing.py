"""Temporal pooling of successive RUL predictions: a distribution that moves smoothly.

A filter's prediction at t can jump from the one at t − Δt although the new observation moved
by less than its noise: early in a life the time to reach the hazard zone is very sensitive to
the growth-rate estimate, and a resampling step or a similarity posterior switching templates
moves the median by thousands of hours in one step. :class:`TemporalPool` reports instead the
exponentially weighted pool of the predictions so far,

    p̃_t = (1 − β) p_t + β p̃_{t−Δt} | (ToE > t),

the previous pooled distribution conditioned on the unit still running at t (its failures
before t are ruled out and the rest renormalised). It is causal (only predictions made before
t enter), a forecast combination over time with weights (1 − β) βᵏ on the prediction k steps
back (an effective memory of 1 / (1 − β) predictions), and it keeps the pooled state bounded:
the pool is compressed to ``n_keep`` equal-weight samples at the mid-quantiles of its
distribution (deterministic, no random draw; censored mass stays censored). β = 0 returns each
prediction unchanged (the same object).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pcm_phm.errors import InputError, is_integer, is_number
from pcm_phm.prognosis.rul import RULDistribution

FloatArray = NDArray[np.float64]


def compress(dist: RULDistribution, n_keep: int) -> RULDistribution:
    """``dist`` as ``n_keep`` equal-weight samples at its quantiles (k + ½)/n (the inverted-CDF
    quantile, as :attr:`RULDistribution.median`; unchanged when it already has at most
    ``n_keep`` samples; the saved state projections are kept).

    >>> d = RULDistribution(0.0, np.array([1.0, 2.0, 3.0, 4.0]), np.full(4, 0.25))
    >>> compress(d, 2).time_of_event.tolist()
    [1.0, 3.0]
    """
    toe = np.asarray(dist.time_of_event, dtype=float)
    if toe.size <= n_keep:
        return dist
    order = np.argsort(toe, kind="stable")
    cum = np.cumsum(np.asarray(dist.weights, dtype=float)[order])
    cum /= cum[-1]
    q = (np.arange(n_keep) + 0.5) / n_keep
    idx = np.minimum(np.searchsorted(cum, q, side="left"), toe.size - 1)
    return RULDistribution(
        dist.t_prediction, toe[order][idx], np.full(n_keep, 1.0 / n_keep), dist.method,
        trajectory_times=dist.trajectory_times, trajectory_quantiles=dist.trajectory_quantiles,
    )  # fmt: skip


class TemporalPool:
    """The exponentially weighted pool of successive predictions (module docstring).

    Parameters
    ----------
    beta : float
        Weight of the previous pooled prediction, in [0, 1) [-]; 0 = no pooling.
    n_keep : int
        Samples the pooled state is compressed to [-].
    """

    def __init__(self, beta: float, n_keep: int = 2000) -> None:
        if not is_number(beta) or not 0.0 <= beta < 1.0:
            raise InputError("beta", beta, "a weight in [0, 1)")
        if not is_integer(n_keep) or n_keep < 10:
            raise InputError("n_keep", n_keep, "an integer >= 10")
        self.beta = float(beta)
        self.n_keep = int(n_keep)
        self._state: RULDistribution | None = None

    def reset(self) -> None:
        """Forget the past predictions (a new element)."""
        self._state = None

    def update(self, dist: RULDistribution) -> RULDistribution:
        """The pooled distribution at ``dist.t_prediction``, which becomes the state."""
        if self.beta == 0.0:
            return dist
        prev, t = self._state, float(dist.t_prediction)
        if prev is not None and t < prev.t_prediction:
            raise InputError(
                "t_prediction", t, f"predictions in time order (after {prev.t_prediction})"
            )
        pooled = dist
        if prev is not None:
            toe = np.asarray(prev.time_of_event, dtype=float)
            alive = toe > t
            if alive.any():
                w = np.asarray(prev.weights, dtype=float)[alive]
                survived = RULDistribution(t, toe[alive], w / w.sum(), dist.method)
                pooled = RULDistribution.mixture([dist, survived], [1.0 - self.beta, self.beta])
        self._state = compress(pooled, self.n_keep)
        return self._state
