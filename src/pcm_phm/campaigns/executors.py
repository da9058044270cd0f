"""Executors: run a plan's chunks in-process, on a local process pool, or on a Dask cluster.

A *plan* (see :class:`PlanLike`; built by :mod:`pcm_phm.campaigns.plans`) lists tasks and runs
any one of them as a pure function of the task (its random draws are seeded from the master
seed and the task index, never from the worker). The unit of distribution is a *chunk*, a
fixed group of consecutive tasks (:class:`~pcm_phm.campaigns.storage.ChunkSpec`):
:func:`run_chunk` runs its tasks in task order and concatenates their records, so a chunk's
table is the same whichever executor, worker or retry computed it. Executors yield the chunks
as they complete (in any order); the runner writes each one as it arrives.

Three executors, chosen by :func:`make_executor`:

- :class:`InProcessExecutor` (``workers=1``): no subprocess, easiest to debug.
- :class:`LocalPoolExecutor` (``workers=N``): :class:`concurrent.futures.ProcessPoolExecutor`;
  the plan is sent once to each worker process (pool initializer), a chunk submission carries
  only its task range. Workers ignore SIGINT: Ctrl-C stops the parent, which cancels the
  chunks not started, lets the running ones end and then ends the workers.
- :class:`DaskExecutor` (``scheduler="tcp://host:port"``): ``distributed.Client``; the plan is
  scattered once to every worker, one Dask task per chunk. Dask itself reschedules the chunks
  of a lost worker; a chunk that keeps killing workers, or a task that raises, surfaces as
  :class:`BuildError` / :class:`TaskError`.
"""

from __future__ import annotations

import os
import re
import signal
import time
import uuid
from collections.abc import Generator, Sequence
from concurrent.futures import FIRST_COMPLETED, CancelledError, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

import cloudpickle
import pandas as pd
from threadpoolctl import threadpool_limits

from pcm_phm.campaigns.storage import ChunkSpec
from pcm_phm.errors import InputError, is_integer

MAX_RESUBMITS = 2
"""Times a Dask chunk cancelled while its cluster runs on is submitted again (a worker lost
between the gather of its result and the scheduler's recomputation can leave the client's
future cancelled; the chunk is deterministic, so running it again gives the same records)."""

__all__ = [
    "BuildError",
    "ChunkExecutor",
    "DaskExecutor",
    "InProcessExecutor",
    "LocalPoolExecutor",
    "PlanLike",
    "TaskError",
    "make_executor",
    "run_chunk",
]

_ADDRESS_RE = re.compile(r"^[a-z][a-z0-9+.-]*://\S+$")


class PlanLike(Protocol):
    """What the engine needs of a plan (``pcm_phm.campaigns.plans.Plan`` satisfies it)."""

    @property
    def kind(self) -> str: ...  # "feature-selection" | "testing"

    @property
    def config(self) -> dict[str, Any]: ...  # JSON-serialisable; fixes the records

    @property
    def master_seed(self) -> int: ...

    @property
    def tasks(self) -> Sequence[Any]: ...  # Task objects with .index (== position), .kind, .payload

    @property
    def extra_manifest(self) -> dict[str, Any]: ...

    def run_task(self, task: Any) -> pd.DataFrame: ...


class TaskError(RuntimeError):
    """A task of the plan raised, or returned something that is not a DataFrame."""


class BuildError(RuntimeError):
    """The execution failed outside the plan: a worker died, the cluster went away."""


def run_chunk(plan: PlanLike, start: int, stop: int) -> pd.DataFrame:
    """Run tasks ``[start, stop)`` of ``plan`` in task order and concatenate their records.

    The BLAS runs single-threaded meanwhile, as in :mod:`pcm_phm.parallel` (one chunk per core;
    OpenBLAS's busy-waiting threads halved two workers' throughput), so the records are also the
    same whichever executor builds them."""
    with threadpool_limits(limits=1):
        return _run_chunk(plan, start, stop)


def _run_chunk(plan: PlanLike, start: int, stop: int) -> pd.DataFrame:
    frames = []
    for position in range(start, stop):
        task = plan.tasks[position]
        if task.index != position:
            raise TaskError(f"plan.tasks[{position}] has index {task.index}: tasks must be 0..n-1")
        try:
            frame = plan.run_task(task)
        except Exception as exc:
            payload = repr(getattr(task, "payload", None))
            payload = payload if len(payload) <= 200 else payload[:197] + "..."
            raise TaskError(
                f"task {position} ({getattr(task, 'kind', '?')}, payload {payload}) failed: "
                f"{type(exc).__name__}: {exc}"
            ) from exc
        if not isinstance(frame, pd.DataFrame):
            raise TaskError(
                f"task {position} returned {type(frame).__name__}, expected a pandas DataFrame"
            )
        frames.append(frame)
    if not frames:
        return pd.DataFrame()
    return pd.concat(frames, ignore_index=True)


class ChunkExecutor(Protocol):
    """Runs chunks of a plan and yields ``(chunk, records)`` as each completes."""

    def describe(self) -> str: ...

    def run(
        self, plan: PlanLike, chunks: Sequence[ChunkSpec]
    ) -> Generator[tuple[ChunkSpec, pd.DataFrame], None, None]: ...


# --------------------------------------------------------------------------------------------
# in-process
# --------------------------------------------------------------------------------------------
class InProcessExecutor:
    """Runs the chunks one after the other in the calling process."""

    def describe(self) -> str:
        """Short human description."""
        return "in-process"

    def run(
        self, plan: PlanLike, chunks: Sequence[ChunkSpec]
    ) -> Generator[tuple[ChunkSpec, pd.DataFrame], None, None]:
        """Yield each chunk's records, in chunk order."""
        for spec in chunks:
            yield spec, run_chunk(plan, spec.start, spec.stop)


# --------------------------------------------------------------------------------------------
# local process pool
# --------------------------------------------------------------------------------------------
_WORKER_PLAN: Any = None


def _init_worker(plan_blob: bytes) -> None:
    """Pool initializer: ignore Ctrl-C (the parent handles it) and unpickle the plan once."""
    global _WORKER_PLAN
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _WORKER_PLAN = cloudpickle.loads(plan_blob)


ABORT_GRACE_S = 120.0  # longest wait for running chunks after Ctrl-C [s]


def _run_chunk_in_worker(start: int, stop: int) -> pd.DataFrame:
    return run_chunk(_WORKER_PLAN, start, stop)


def _abort_pool(pool: ProcessPoolExecutor, grace_s: float = ABORT_GRACE_S) -> None:
    """Stop a pool: cancel what has not started, let the running chunks end (their results are
    dropped), and only past ``grace_s`` [s] end the workers. Killing workers mid-task can leave
    the pool's queues locked and hang the interpreter at exit (a CPython limitation), so the
    graceful path comes first; a second Ctrl-C during the grace period kills them at once."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + grace_s
    try:
        for process in processes:
            process.join(timeout=max(0.0, deadline - time.monotonic()))
    except KeyboardInterrupt:
        pass
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5.0)


class LocalPoolExecutor:
    """Runs the chunks on ``workers`` local processes (:class:`ProcessPoolExecutor`)."""

    def __init__(self, workers: int) -> None:
        self.workers = int(workers)

    def describe(self) -> str:
        """Short human description."""
        return f"local pool ({self.workers} workers)"

    def run(
        self, plan: PlanLike, chunks: Sequence[ChunkSpec]
    ) -> Generator[tuple[ChunkSpec, pd.DataFrame], None, None]:
        """Yield each chunk's records as it completes."""
        if not chunks:
            return
        blob = cloudpickle.dumps(plan)
        pool = ProcessPoolExecutor(
            max_workers=min(self.workers, len(chunks)),
            initializer=_init_worker,
            initargs=(blob,),
        )
        finished = False
        try:
            pending: dict[Future[pd.DataFrame], ChunkSpec] = {
                pool.submit(_run_chunk_in_worker, spec.start, spec.stop): spec for spec in chunks
            }
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in sorted(done, key=lambda f: pending[f].index):
                    spec = pending.pop(future)
                    try:
                        frame = future.result()
                    except BrokenProcessPool as exc:
                        raise BuildError(
                            f"a worker process died (killed or out of memory) while chunk "
                            f"{spec.index} (tasks {spec.start}-{spec.stop - 1}) was running; the "
                            "chunks written so far are kept: run the same build again to resume"
                        ) from exc
                    yield spec, frame
            finished = True
        finally:
            if finished:
                pool.shutdown(wait=True)
            else:
                _abort_pool(pool)


# --------------------------------------------------------------------------------------------
# Dask distributed
# --------------------------------------------------------------------------------------------
class DaskExecutor:
    """Runs the chunks on the Dask cluster whose scheduler listens at ``address``.

    Start one with ``dask scheduler`` and ``dask worker ADDRESS --nthreads 1 --nworkers N``
    (one thread a process: the simulations are CPU-bound and hold the GIL). Dask's nanny sets
    ``MALLOC_TRIM_THRESHOLD_=65536`` in its workers, which switches off glibc's dynamic mmap
    threshold: every array above 128 kB is then mmap'ed and page-faulted afresh (a NumPy-heavy
    toy task ran 3.5x slower). For simulation workers unset it with a Dask config file
    (``DASK_CONFIG=dir``, ``dir/*.yaml``)::

        distributed:
          nanny:
            pre-spawn-environ:
              MALLOC_TRIM_THRESHOLD_: null
    """

    def __init__(self, address: str, *, timeout_s: float = 30.0) -> None:
        self.address = address
        self.timeout_s = float(timeout_s)  # to connect and to see a first worker [s]

    def describe(self) -> str:
        """Short human description."""
        return f"dask {self.address}"

    def _connect(self) -> Any:
        # lazy: Dask's client (about 1 s) only with a scheduler address
        from distributed import Client

        try:
            client = Client(self.address, timeout=self.timeout_s, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise InputError(
                "scheduler",
                self.address,
                f"the address of a running Dask scheduler (could not connect: {exc})",
            ) from None
        try:
            client.wait_for_workers(1, timeout=self.timeout_s)
        except TimeoutError:
            client.close()
            raise BuildError(
                f"no Dask worker joined the scheduler {self.address} within {self.timeout_s:g} s "
                f"(start some with: dask worker {self.address} --nthreads 1)"
            ) from None
        return client

    def run(
        self, plan: PlanLike, chunks: Sequence[ChunkSpec]
    ) -> Generator[tuple[ChunkSpec, pd.DataFrame], None, None]:
        """Yield each chunk's records as it completes on the cluster."""
        if not chunks:
            return
        # lazy: Dask's client (about 1 s) only with a scheduler address
        from distributed import as_completed

        client = self._connect()
        pending: dict[Any, ChunkSpec] = {}
        try:
            try:
                plan_future = client.scatter(plan, broadcast=True, hash=False)
            except Exception as exc:
                raise BuildError(f"the plan could not be sent to the Dask workers: {exc}") from exc
            token = uuid.uuid4().hex[:8]
            resubmits: dict[int, int] = {}

            def submit(spec: ChunkSpec) -> Any:
                attempt = resubmits.get(spec.index, 0)
                future = client.submit(
                    run_chunk,
                    plan_future,
                    spec.start,
                    spec.stop,
                    key=f"pcm-phm-chunk-{spec.index:05d}-{token}-{attempt}",
                    pure=False,
                )
                pending[future] = spec
                return future

            for spec in chunks:
                submit(spec)
            completed = as_completed(
                list(pending), loop=client.loop, with_results=True, raise_errors=False
            )
            for future, result in completed:  # results gathered in the background
                spec = pending.pop(future)
                if not isinstance(result, pd.DataFrame) and future.status != "error":
                    # a background gather that raced with a lost worker: wait for Dask's
                    # recomputation (a really cancelled future raises at once)
                    try:
                        result = future.result()
                    except Exception as exc:
                        result = exc
                if (
                    isinstance(result, CancelledError)
                    and future.status != "error"
                    and resubmits.get(spec.index, 0) < MAX_RESUBMITS
                    and client.status == "running"
                ):  # cancelled while the cluster lives on (a lost worker's race): run it again
                    resubmits[spec.index] = resubmits.get(spec.index, 0) + 1
                    completed.add(submit(spec))
                    continue
                if not isinstance(result, pd.DataFrame):  # run_chunk returns nothing else
                    # an exception (status "error") or a CancelledError (cluster gone); the
                    # status alone is not enough: a chunk whose result lived on a worker that
                    # died is "lost"/"pending" again while its gathered copy is already here
                    error = future.exception() if future.status == "error" else result
                    if isinstance(error, TaskError):
                        raise error
                    raise BuildError(
                        f"chunk {spec.index} (tasks {spec.start}-{spec.stop - 1}) failed on the "
                        f"Dask cluster: {type(error).__name__}: {error}; the chunks written so far "
                        "are kept: run the same build again to resume"
                    ) from (error if isinstance(error, BaseException) else None)
                future.release()
                frame = result
                yield spec, frame
        finally:
            if pending:
                client.cancel(list(pending))
            client.close()


# --------------------------------------------------------------------------------------------
# choice
# --------------------------------------------------------------------------------------------
def make_executor(workers: int | None = None, scheduler: str | None = None) -> ChunkExecutor:
    """The executor for ``workers`` local processes or a Dask ``scheduler`` address.

    ``workers=None`` uses every CPU (:func:`os.cpu_count`); ``workers=1`` runs in-process.
    ``workers`` and ``scheduler`` are exclusive.

    >>> make_executor(workers=1).describe()
    'in-process'
    >>> make_executor(scheduler="tcp://127.0.0.1:8786").describe()
    'dask tcp://127.0.0.1:8786'
    """
    if scheduler is not None:
        if workers is not None:
            raise InputError(
                "workers", workers, "unset when a Dask scheduler is given (the cluster decides)"
            )
        if not isinstance(scheduler, str) or not _ADDRESS_RE.match(scheduler):
            raise InputError(
                "scheduler", scheduler, "a Dask scheduler address like tcp://host:port"
            )
        return DaskExecutor(scheduler)
    if workers is None:
        workers = os.cpu_count() or 1
    if not is_integer(workers) or workers < 1:
        raise InputError("workers", workers, "an integer >= 1")
    if workers == 1:
        return InProcessExecutor()
    return LocalPoolExecutor(workers)
