"""pcm_phm.parallel.fork_map: forked workers give the serial results, in order."""

from __future__ import annotations

import os

import numpy as np

from pcm_phm.parallel import fork_map


def test_fork_map_gives_the_serial_results_in_order_from_forked_workers() -> None:
    """A closure over local data (nothing pickled on the way in), each item its own seed: two
    workers return what one does, in item order, from other processes whose BLAS is
    single-threaded."""
    from threadpoolctl import threadpool_info

    table = np.arange(12.0)

    def work(k: int) -> tuple[float, int, int]:
        x = np.random.default_rng(k).standard_normal((60, 60)) + table[k]
        blas = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
        return float(np.linalg.eigvalsh(x @ x.T).sum()), os.getpid(), max(blas, default=1)

    serial = list(fork_map(work, list(range(12)), 1))
    forked = list(fork_map(work, list(range(12)), 2))
    assert [r[0] for r in forked] == [r[0] for r in serial]
    assert {r[1] for r in serial} == {os.getpid()}
    assert os.getpid() not in {r[1] for r in forked}
    assert {r[2] for r in forked} == {1}
    assert list(fork_map(work, [], 2)) == []
