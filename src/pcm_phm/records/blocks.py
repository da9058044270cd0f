"""Block means of recorded samples, streaming (:class:`BlockAverager`) and batch (:func:`block_means`).

Samples are averaged on a fixed grid of blocks ``[t0 + k·Δ, t0 + (k+1)·Δ)`` from the first sample
t0. A block is closed, and stamped with its end ``t0 + (k+1)·Δ``, by the first sample at or after
its end (or by :meth:`BlockAverager.advance`), so a block's value uses only samples before its
stamp (causal). Empty blocks (gaps) give no value. With a flow column, samples where the pump is
not delivering (flow below ``min_flow_fraction`` of a reference flow) are left out; the reference
is ``reference_flow`` if given, else the largest block-mean flow of the blocks already closed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pcm_phm.errors import InputError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Blocks:
    """Block means of a run: ``time`` (stamp: end of each block) [time unit], ``dp_pa`` [Pa],
    and ``start``, the time of the run's first sample (the new filter; None if unknown)."""

    time: FloatArray
    dp_pa: FloatArray
    start: float | None = None


class BlockAverager:
    """Streaming block means on the grid ``[t0 + kΔ, t0 + (k+1)Δ)`` (see the module docstring).

    >>> b = BlockAverager(5.0, 0.0)
    >>> b.push(np.arange(7.0), np.arange(7.0))
    (array([5.]), array([2.]))
    >>> b.advance(10.0)
    (array([10.]), array([5.5]))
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
        self._sum = 0.0
        self._n = 0
        self._flow_sum = 0.0
        self._flow_n = 0
        self._flow_max = 0.0

    def _index(self, t: FloatArray) -> NDArray[np.int64]:
        return np.floor((t - self.t0) / self.block_dt + 1e-9).astype(np.int64)

    def _close(self, stamps: list[float], means: list[float]) -> None:
        if self._n:
            stamps.append(self.t0 + (self._k + 1) * self.block_dt)
            means.append(self._sum / self._n)
        if self._flow_n:
            self._flow_max = max(self._flow_max, self._flow_sum / self._flow_n)
        self._sum, self._n, self._flow_sum, self._flow_n = 0.0, 0, 0.0, 0

    def push(
        self, time: FloatArray, dp_pa: FloatArray, flow: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Add samples (increasing times); returns the (stamp, mean) of every block they close."""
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
            zz = z[a:b]
            if q is not None:
                qq = q[a:b]
                ref = self.reference_flow if self.reference_flow is not None else self._flow_max
                keep = qq >= self.min_flow_fraction * ref
                self._flow_sum += float(qq.sum())
                self._flow_n += int(qq.size)
                zz = zz[keep]
            self._sum += float(zz.sum())
            self._n += int(zz.size)
        return np.array(stamps), np.array(means)

    def advance(self, now: float) -> tuple[FloatArray, FloatArray]:
        """Close the open block if ``now`` is at or past its end (no sample needed)."""
        stamps: list[float] = []
        means: list[float] = []
        if int(self._index(np.array([float(now)]))[0]) > self._k:
            self._close(stamps, means)
            self._k += 1
        return np.array(stamps), np.array(means)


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
