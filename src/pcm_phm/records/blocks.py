"""Robust block means of recorded samples, streaming (:class:`BlockAverager`) and batch
(:func:`block_means`).

Samples are averaged on a fixed grid of blocks ``[t0 + k·Δ, t0 + (k+1)·Δ)`` from the first sample
t0. A block is closed, and stamped with its end ``t0 + (k+1)·Δ``, by the first sample at or after
its end (or by :meth:`BlockAverager.advance`), so a block's value uses only samples before its
stamp (causal). Empty blocks (gaps) give no value. With a flow column, samples where the pump is
not delivering (flow below ``min_flow_fraction`` of a reference flow) are left out; the reference
is ``reference_flow`` if given, else the largest block-mean flow of the blocks already closed.
Dropouts (readings of exactly 0), stuck readings and spikes are flagged and left out of the
mean (:class:`BlockAverager`), never averaged in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pcm_phm.errors import InputError

FloatArray = NDArray[np.float64]

STUCK_RUN = 5
"""A reading repeated this many times in a row (bit for bit) is stuck: from the 5th repeat on its
samples are left out. A live transducer's noise makes even two equal consecutive readings rare
(PHME20: at most 2 in a row at 10 Hz); estimate, not tuned on any scored run."""
NEGATIVE_SIGMAS = 5.0
"""A block whose mean is below 0 by more than this many standard errors is a negative pressure
drop beyond the sensor's noise (a flow cannot run up a filter: the ports are swapped, or the
zero is wrong); counted, never read as a clean filter by the caller. Estimate."""
SCALE_BLOCKS = 20
"""Blocks whose MADs make the noise scale of the spike test (20 s at 1-s blocks)."""
OUTLIER_MADS = 5.0
"""Samples farther than this many noise scales (1.4826·MAD ≈ σ for Gaussian noise) from their
block's median are spikes, left out of the block's mean. At 5 σ clean Gaussian noise loses one
sample in 1.7 million; estimate, not tuned on any scored run."""


@dataclass(frozen=True)
class Blocks:
    """Block means of a run: ``time`` (stamp: end of each block) [time unit], ``dp_pa`` [Pa],
    and ``start``, the time of the run's first sample (the new filter; None if unknown)."""

    time: FloatArray
    dp_pa: FloatArray
    start: float | None = None


class BlockAverager:
    """Streaming robust block means on the grid ``[t0 + kΔ, t0 + (k+1)Δ)`` (module docstring).

    Per block, the samples a rig or an aircraft spoils are kept out, counted, and never averaged
    in: a reading of exactly 0 (a dropout: ``dropouts``; once a block has read another level),
    the samples of a stuck reading (the same value :data:`STUCK_RUN` or more times in a row, from
    its :data:`STUCK_RUN`-th repeat on, once a block has shown noise: ``stuck``), and outliers beyond :data:`OUTLIER_MADS` scaled median absolute deviations from
    the block's median (spikes: ``outliers``); the block's value is the mean of the rest.

    >>> b = BlockAverager(5.0, 0.0)
    >>> b.push(np.arange(7.0), np.arange(7.0))
    (array([5.]), array([2.]))
    >>> b.advance(10.0)
    (array([10.]), array([5.5]))
    >>> b = BlockAverager(10.0, 0.0)
    >>> z = np.array([1.0, 1.1, 0.9, 1.0, 50.0, 1.05, 0.9, 0.95, 1.0, 1.1])
    >>> b.push(np.arange(21.0), np.r_[z, 0.0, z[1:], 1.0])[1].round(4).tolist()
    [1.0, 1.0]
    >>> b.outliers, b.dropouts
    (2, 1)
    """

    def __init__(
        self,
        block_dt: float,
        t0: float,
        min_flow_fraction: float = 0.5,
        reference_flow: float | None = None,
    ) -> None:
        self.block_dt = float(block_dt)
        self.t0 = float(t0)
        self.min_flow_fraction = float(min_flow_fraction)
        self.reference_flow = reference_flow
        self._k = 0
        self._values: list[float] = []
        self._flow_sum = 0.0
        self._flow_n = 0
        self._flow_max = 0.0
        self._last = math.nan
        self._repeats = 0
        self._scales: list[float] = []  # scaled MADs of the last closed blocks
        self._level = math.nan  # value of the last closed block
        self._live = False  # its samples scattered (a live, noisy reading)
        self.dropouts = 0
        self.stuck = 0
        self.outliers = 0
        self.negative = 0  # blocks whose mean lies below 0 by more than NEGATIVE_SIGMAS

    def _index(self, t: FloatArray) -> NDArray[np.int64]:
        return np.floor((t - self.t0) / self.block_dt + 1e-9).astype(np.int64)

    def _close(self, stamps: list[float], means: list[float]) -> None:
        if self._values:
            z = np.asarray(self._values, dtype=float)
            keep = _inliers(z, self._scales)
            self.outliers += int(z.size - keep.sum())
            stamps.append(self.t0 + (self._k + 1) * self.block_dt)
            self._level = float(z[keep].mean())
            self._live = bool(z.size > 1 and np.ptp(z[keep]) > 0)
            n = int(keep.sum())
            spread = float(np.std(z[keep])) if n > 1 else 0.0
            if self._level < 0 and -self._level > NEGATIVE_SIGMAS * spread / np.sqrt(n):
                self.negative += 1  # a pressure drop below 0 beyond its noise: ports swapped?
            means.append(self._level)
        if self._flow_n:
            self._flow_max = max(self._flow_max, self._flow_sum / self._flow_n)
        self._values, self._flow_sum, self._flow_n = [], 0.0, 0

    def _valid(self, z: FloatArray) -> NDArray[np.bool_]:
        """Dropouts and stuck readings among consecutive samples of one block (the repeats
        counted across calls). A 0 is a dropout once a closed block has read a level other than
        0, and a repeat is stuck once a closed block has scattered: a quantised reading that sits
        on one value (a clean filter at rest on a coarse transducer) is neither."""
        ok = np.ones(z.size, dtype=bool)
        zero_is_dropout = math.isfinite(self._level) and self._level != 0.0
        for i, v in enumerate(z.tolist()):
            self._repeats = self._repeats + 1 if v == self._last else 1
            self._last = v
            if v == 0.0 and zero_is_dropout:
                ok[i] = False
                self.dropouts += 1
            elif self._repeats >= STUCK_RUN and self._live:
                ok[i] = False
                self.stuck += 1
        return ok

    def push(
        self, time: FloatArray, dp_pa: FloatArray, flow: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Add samples (increasing times); returns the (stamp, value) of every block they close."""
        idx = self._index(np.asarray(time, dtype=float))
        stamps: list[float] = []
        means: list[float] = []
        z = np.asarray(dp_pa, dtype=float)
        q = None if flow is None else np.asarray(flow, dtype=float)
        # run over the samples block by block (a block's reference flow is fixed at its start)
        starts = np.flatnonzero(np.r_[True, idx[1:] != idx[:-1]])
        ends = np.r_[starts[1:], idx.size]
        for a, b in zip(starts, ends, strict=True):
            k = int(idx[a])
            if k != self._k:
                self._close(stamps, means)
                self._k = k
            keep = self._valid(z[a:b])  # after the close: what it reads is chunking-free
            if q is not None:
                qq = q[a:b]
                ref = self.reference_flow if self.reference_flow is not None else self._flow_max
                keep = keep & (qq >= self.min_flow_fraction * ref)
                self._flow_sum += float(qq.sum())
                self._flow_n += int(qq.size)
            self._values += z[a:b][keep].tolist()
        return np.array(stamps), np.array(means)

    def advance(self, now: float) -> tuple[FloatArray, FloatArray]:
        """Close the open block if ``now`` is at or past its end (no sample needed)."""
        stamps: list[float] = []
        means: list[float] = []
        if int(self._index(np.array([float(now)]))[0]) > self._k:
            self._close(stamps, means)
            self._k += 1
        return np.array(stamps), np.array(means)


def _inliers(z: FloatArray, scales: list[float]) -> NDArray[np.bool_]:
    """Samples within :data:`OUTLIER_MADS` noise scales of the block's median (all of them with
    fewer than 3 samples or no scale). The scale is the larger of the block's own scaled MAD and
    the median of the last :data:`SCALE_BLOCKS` blocks' (a few samples' MAD is itself noisy);
    the block's MAD joins that memory."""
    if z.size < 3:
        return np.ones(z.size, dtype=bool)
    med = float(np.median(z))
    own = 1.4826 * float(np.median(np.abs(z - med)))
    scale = max(own, float(np.median(scales))) if scales else own
    scales.append(own)
    del scales[:-SCALE_BLOCKS]
    if not scale > 0:
        return np.ones(z.size, dtype=bool)
    return np.asarray(np.abs(z - med) <= OUTLIER_MADS * scale)


def block_means(
    time: FloatArray,
    dp_pa: FloatArray,
    block_dt: float,
    flow: FloatArray | None = None,
    min_flow_fraction: float = 0.5,
    reference_flow: float | None = None,
) -> Blocks:
    """Block means of a whole recording (offline: training runs), the last block included.

    Same grid and rules as :class:`BlockAverager`; the final, possibly partial, block is closed
    at the end of the recording.

    >>> b = block_means(np.arange(10.0), np.arange(10.0), 5.0)
    >>> b.time.tolist(), b.dp_pa.tolist()
    ([5.0, 10.0], [2.0, 7.0])
    """
    if not block_dt > 0:
        raise InputError("block_dt", block_dt, "a positive time step")
    t = np.asarray(time, dtype=float)
    avg = BlockAverager(block_dt, float(t[0]), min_flow_fraction, reference_flow)
    s1, m1 = avg.push(t, np.asarray(dp_pa, dtype=float), flow)
    s2, m2 = avg.advance(float(t[-1]) + block_dt)
    return Blocks(np.r_[s1, s2], np.r_[m1, m2], start=float(t[0]))
