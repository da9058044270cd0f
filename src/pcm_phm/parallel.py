"""A function mapped over items in forked processes, for the stages that run in this process
(the prognosis of a fleet's histories, the sensor study's classes, PHME20's runs).

The workers are forked, so they inherit the function and the items (closures included):
nothing is pickled on the way in, only the results on the way back. Each worker's BLAS is
single-threaded: one process per core, and OpenBLAS's own threads busy-waiting between small
matrix products halved the throughput of two processes on two cores. Every caller gives each
item its own seed, so the results do not depend on the number of workers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

_WORK: tuple[Callable[[Any], Any], Sequence[Any]] | None = None


def _call(index: int) -> Any:
    assert _WORK is not None  # set by fork_map before the pool forks
    fn, items = _WORK
    return fn(items[index])


def fork_map(fn: Callable[[T], R], items: Sequence[T], workers: int = 1) -> Iterator[R]:
    """``fn(item)`` for each of ``items``, in order: in this process when ``workers`` <= 1 or
    there is one item, else in ``min(workers, len(items))`` forked processes."""
    n = min(int(workers), len(items))
    if n <= 1:
        for item in items:
            yield fn(item)
        return
    # lazy: process pools and threadpoolctl (about 30 ms) only with workers > 1
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from threadpoolctl import threadpool_limits

    global _WORK
    _WORK = (fn, items)
    try:
        with ProcessPoolExecutor(
            n,
            mp_context=multiprocessing.get_context("fork"),
            initializer=threadpool_limits,
            initargs=(1,),
        ) as pool:
            yield from pool.map(_call, range(len(items)))
    finally:
        _WORK = None
