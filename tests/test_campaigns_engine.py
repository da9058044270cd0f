"""Database engine: storage, resume after interruptions, executors (local pool, real Dask cluster).

The engine is exercised with a toy plan (cheap, deterministic, seeded per task from
``SeedSequence(master_seed, spawn_key=(index,))`` like the real plans) whose failure switches
(raise, or kill the worker process, at task k) are not part of its config, so an interrupted
build and a clean one describe the same database.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import cloudpickle
import numpy as np
import pandas as pd
import pytest

from pcm_phm.campaigns.executors import (
    BuildError,
    DaskExecutor,
    InProcessExecutor,
    LocalPoolExecutor,
    TaskError,
    make_executor,
)
from pcm_phm.campaigns.runner import build_database, database_info, load_records
from pcm_phm.campaigns.storage import (
    ChunkSpec,
    canonical_json,
    chunk_specs,
    config_hash,
    default_chunk_size,
)
from pcm_phm.errors import InputError

# Dask workers cannot import this test module: ship the toy plan's code by value.
cloudpickle.register_pickle_by_value(sys.modules[__name__])


@dataclass(frozen=True)
class ToyTask:
    index: int
    kind: str
    payload: dict


@dataclass(frozen=True)
class ToyPlan:
    """A cheap plan: task i gives 1 + i % 3 windows of seeded random 'occlusion'."""

    n_tasks: int = 12
    master_seed: int = 7
    kind: str = "feature-selection"
    # execution switches, deliberately outside ``config``:
    sleep_s: float = 0.0  # per task [s]
    fail_at: int | None = None  # this task raises
    crash_at: int | None = None  # this task kills its process, once (marker file)
    crash_marker: str | None = None
    block_from: int | None = None  # tasks from this index wait for ``block_marker`` (max 4 s)
    block_marker: str | None = None

    @property
    def config(self) -> dict[str, Any]:
        return {"n_tasks": self.n_tasks, "max_windows": 3}

    @property
    def tasks(self) -> list[ToyTask]:
        return [ToyTask(i, self.kind, {"level": i % 4}) for i in range(self.n_tasks)]

    @property
    def extra_manifest(self) -> dict[str, Any]:
        return {"phi_crit": 0.5, "hazard_phi": [0.45, 0.55]}

    def run_task(self, task: ToyTask) -> pd.DataFrame:
        if self.sleep_s:
            time.sleep(self.sleep_s)
        if self.block_from is not None and task.index >= self.block_from and self.block_marker:
            # 20 held tasks x 4 s on 2 workers: the build cannot end before the signal, and a
            # worker still running when the parent stops is done within seconds
            deadline = time.monotonic() + 4.0
            while not Path(self.block_marker).exists() and time.monotonic() < deadline:
                time.sleep(0.05)
        if task.index == self.fail_at:
            raise ValueError("toy failure")
        if task.index == self.crash_at and self.crash_marker is not None:
            marker = Path(self.crash_marker)
            if not marker.exists():
                marker.write_text("crashed once")
                os._exit(3)
        rng = np.random.default_rng(
            np.random.SeedSequence(self.master_seed, spawn_key=(task.index,))
        )
        n = 1 + task.index % 3
        return pd.DataFrame(
            {
                "sim_id": task.index,
                "level": task.payload["level"],
                "window": np.arange(n),
                "condition": ["hover", "cruise", "ground"][task.index % 3],
                "occlusion": rng.random(n),
                "healthy": task.index % 2 == 0,
            }
        )


def direct_table(plan: ToyPlan) -> pd.DataFrame:
    """The expected table, computed without the engine."""
    return pd.concat([plan.run_task(t) for t in plan.tasks], ignore_index=True)


def chunk_mtimes(db: Path) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in sorted((db / "data").iterdir())}


# --------------------------------------------------------------------------------------------
# identity and chunking
# --------------------------------------------------------------------------------------------
def test_config_hash_is_sha256_of_canonical_json_and_order_free():
    by_hand = hashlib.sha256(b'{"config":{"a":1,"b":[2.5,"x"]},"kind":"testing"}').hexdigest()
    assert config_hash("testing", {"b": [2.5, "x"], "a": 1}) == by_hand
    assert config_hash("testing", {"a": 1, "b": [2.5, "x"]}) == by_hand
    assert config_hash("feature-selection", {"a": 1, "b": [2.5, "x"]}) != by_hand
    assert canonical_json({"x": np.float64(0.5), "n": np.int64(3)}) == '{"n":3,"x":0.5}'
    with pytest.raises(ValueError):
        canonical_json({"x": float("nan")})


@pytest.mark.parametrize(("n_tasks", "size"), [(1, 1), (10, 3), (4200, 42), (9, 9)])
def test_chunks_cover_every_task_once_in_order(n_tasks, size):
    specs = chunk_specs(n_tasks, size)
    covered = [i for s in specs for i in range(s.start, s.stop)]
    assert covered == list(range(n_tasks))
    assert [s.index for s in specs] == list(range(len(specs)))
    assert all(s.n_tasks == size for s in specs[:-1]) and 1 <= specs[-1].n_tasks <= size
    assert 1 <= default_chunk_size(n_tasks) <= 500


# --------------------------------------------------------------------------------------------
# builds
# --------------------------------------------------------------------------------------------
def test_build_writes_the_plans_records_and_a_manifest(tmp_path):
    plan = ToyPlan(n_tasks=10)
    report = build_database(plan, tmp_path / "db", workers=1, chunk_size=3, quiet=True)
    expected = direct_table(plan)
    table = pd.read_parquet(tmp_path / "db" / "data")  # the documented way to read it
    pd.testing.assert_frame_equal(table, expected)
    pd.testing.assert_frame_equal(load_records(tmp_path / "db"), expected)

    manifest = json.loads((tmp_path / "db" / "manifest.json").read_text())
    assert manifest["complete"] is True
    assert manifest["n_records"] == len(expected) == report.n_records == report.records_written
    assert manifest["config_hash"] == config_hash(plan.kind, plan.config)
    assert manifest["seed"] == plan.master_seed and manifest["kind"] == plan.kind
    assert manifest["phi_crit"] == 0.5 and manifest["hazard_phi"] == [0.45, 0.55]
    assert manifest["chunks_done"] == [0, 1, 2, 3] and report.chunks_written == 4
    assert manifest["builds"][-1]["executor"] == "in-process"
    assert manifest["builds"][-1]["records_written"] == len(expected)
    assert sorted(os.listdir(tmp_path / "db" / "data")) == [
        f"part-{i:05d}.parquet" for i in range(4)
    ]
    info = database_info(tmp_path / "db")
    assert info["chunk_files"] == 4 and info["columns"]["occlusion"] == "double"


def test_same_records_whatever_the_workers_and_chunk_size(tmp_path):
    plan = ToyPlan(n_tasks=17)
    one = build_database(plan, tmp_path / "w1", workers=1, quiet=True)
    two = build_database(plan, tmp_path / "w2", workers=2, chunk_size=2, quiet=True)
    assert one.executor == "in-process" and two.executor == "local pool (2 workers)"
    pd.testing.assert_frame_equal(load_records(tmp_path / "w1"), load_records(tmp_path / "w2"))
    pd.testing.assert_frame_equal(load_records(tmp_path / "w2"), direct_table(plan))
    # another seed gives other records
    other = build_database(replace(plan, master_seed=8), tmp_path / "s8", workers=1, quiet=True)
    assert other.n_records == one.n_records
    assert not np.allclose(load_records(tmp_path / "s8").occlusion, direct_table(plan).occlusion)


def test_rerun_into_a_complete_database_does_nothing(tmp_path, capsys):
    plan = ToyPlan(n_tasks=8)
    build_database(plan, tmp_path / "db", workers=1, chunk_size=2, quiet=True)
    before = chunk_mtimes(tmp_path / "db")
    manifest_before = (tmp_path / "db" / "manifest.json").read_bytes()
    report = build_database(plan, tmp_path / "db", workers=2, chunk_size=2)
    assert (tmp_path / "db" / "manifest.json").read_bytes() == manifest_before
    assert report.already_complete and report.records_written == 0 and report.chunks_written == 0
    assert report.chunks_skipped == 4
    assert chunk_mtimes(tmp_path / "db") == before
    assert "nothing to do" in capsys.readouterr().err


def test_database_of_another_config_or_seed_is_refused(tmp_path):
    build_database(ToyPlan(n_tasks=6), tmp_path / "db", workers=1, quiet=True)
    before = chunk_mtimes(tmp_path / "db")
    for other in (
        ToyPlan(n_tasks=7),
        ToyPlan(n_tasks=6, master_seed=99),
        ToyPlan(6, kind="testing"),
    ):
        with pytest.raises(InputError, match="overwrite") as info:
            build_database(other, tmp_path / "db", workers=1, quiet=True)
        assert info.value.field == "out"
    assert chunk_mtimes(tmp_path / "db") == before


def test_overwrite_replaces_the_database(tmp_path):
    build_database(ToyPlan(n_tasks=6), tmp_path / "db", workers=1, chunk_size=1, quiet=True)
    new = ToyPlan(n_tasks=4, master_seed=3)
    report = build_database(new, tmp_path / "db", workers=1, overwrite=True, quiet=True)
    assert report.chunks_skipped == 0 and report.complete
    pd.testing.assert_frame_equal(load_records(tmp_path / "db"), direct_table(new))
    manifest = database_info(tmp_path / "db")
    assert manifest["config"] == new.config and manifest["seed"] == 3
    assert manifest["chunk_files"] == manifest["n_chunks"]  # no chunk of the old database left


def test_a_folder_that_is_not_a_database_is_refused_even_with_overwrite(tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("precious")
    for overwrite in (False, True):
        with pytest.raises(InputError, match="notes.txt"):
            build_database(ToyPlan(), folder, workers=1, overwrite=overwrite, quiet=True)
    assert (folder / "notes.txt").read_text() == "precious"
    assert sorted(os.listdir(folder)) == ["notes.txt"]
    with pytest.raises(InputError, match="file"):
        build_database(ToyPlan(), folder / "notes.txt", workers=1, quiet=True)
    with pytest.raises(InputError, match="manifest"):
        load_records(folder)


# --------------------------------------------------------------------------------------------
# interruptions and resume
# --------------------------------------------------------------------------------------------
def test_a_failing_task_surfaces_and_the_rerun_finishes_the_same_table(tmp_path):
    plan = ToyPlan(n_tasks=10)
    with pytest.raises(TaskError, match=r"task 7 .*ValueError: toy failure"):
        build_database(
            replace(plan, fail_at=7), tmp_path / "db", workers=1, chunk_size=2, quiet=True
        )
    manifest = database_info(tmp_path / "db")
    assert manifest["complete"] is False and manifest["chunks_done"] == [0, 1, 2]
    with pytest.raises(InputError, match="complete"):
        load_records(tmp_path / "db")
    partial = load_records(tmp_path / "db", allow_incomplete=True)
    assert partial.sim_id.max() == 5

    report = build_database(plan, tmp_path / "db", workers=1, quiet=True)  # chunk size kept
    assert report.chunks_skipped == 3 and report.chunks_written == 2
    pd.testing.assert_frame_equal(load_records(tmp_path / "db"), direct_table(plan))


def test_a_killed_worker_process_surfaces_and_the_rerun_finishes(tmp_path):
    plan = ToyPlan(n_tasks=12)
    crashing = replace(plan, crash_at=9, crash_marker=str(tmp_path / "crashed"))
    with pytest.raises(BuildError, match="worker process died"):
        build_database(crashing, tmp_path / "db", workers=2, chunk_size=1, quiet=True)
    assert database_info(tmp_path / "db")["complete"] is False
    report = build_database(plan, tmp_path / "db", workers=2, quiet=True)
    assert report.complete and report.chunks_skipped >= 1
    pd.testing.assert_frame_equal(load_records(tmp_path / "db"), direct_table(plan))


_SUBPROCESS_BUILD = """
import importlib.util, signal, sys
# A terminal's Ctrl-C: restore Python's handler even when this test runs in a background job,
# whose shell started it with SIGINT ignored (then inherited, and KeyboardInterrupt never comes).
signal.signal(signal.SIGINT, signal.default_int_handler)
spec = importlib.util.spec_from_file_location("toy_engine_tests", {module!r})
module = importlib.util.module_from_spec(spec)
sys.modules["toy_engine_tests"] = module
spec.loader.exec_module(module)
from pcm_phm.campaigns.runner import build_database
plan = module.ToyPlan(n_tasks=30, sleep_s=0.1, block_from=10, block_marker={marker!r})
build_database(plan, {out!r}, workers=2, chunk_size=2, quiet={quiet})
"""


def _start_build_and_wait_for_chunks(out: Path, n_chunks: int, quiet: bool = True):
    marker = str(out.parent / "never-created")  # tasks >= 10 wait: the build cannot finish early
    script = _SUBPROCESS_BUILD.format(module=__file__, out=str(out), quiet=quiet, marker=marker)
    proc = subprocess.Popen(
        [sys.executable, "-c", script], start_new_session=True, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and proc.poll() is None:
        if (
            out.joinpath("data").is_dir()
            and len(list(out.joinpath("data").glob("part-*"))) >= n_chunks
        ):
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the build ended before it could be interrupted"
    return proc


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def test_sigkill_midway_then_rerun_gives_the_uninterrupted_table(tmp_path):
    out = tmp_path / "db"
    proc = _start_build_and_wait_for_chunks(out, 3)
    try:
        with pytest.raises(InputError, match="no other build"):  # the folder is locked
            build_database(ToyPlan(n_tasks=30), out, workers=1, quiet=True)
        os.killpg(proc.pid, signal.SIGKILL)  # the build and its pool workers
    finally:
        proc.wait(timeout=30)
        proc.stderr.close()
    manifest = database_info(out)
    assert manifest["complete"] is False
    n_done = manifest["chunk_files"]
    assert 3 <= n_done <= 5  # tasks >= 10 (chunks >= 5) were held back
    leftovers = [p.name for p in (out / "data").iterdir() if not p.name.startswith("part-")]
    assert all(n.startswith(".") and n.endswith(".tmp") for n in leftovers)  # a write cut short
    # readers ignore them; the manifest may lag one chunk behind the files (they are the truth)
    assert len(pd.read_parquet(out / "data")) >= manifest["n_records"]

    plan = ToyPlan(n_tasks=30)  # same config, no sleeping
    report = build_database(plan, out, workers=1, quiet=True)
    assert report.chunks_skipped >= n_done - 1  # the chunk being renamed at the kill may count
    assert report.chunks_skipped + report.chunks_written == 15
    pd.testing.assert_frame_equal(load_records(out), direct_table(plan))
    assert sorted(p.name for p in (out / "data").iterdir()) == [
        f"part-{i:05d}.parquet" for i in range(15)
    ]


def test_ctrl_c_stops_the_workers_and_the_rerun_finishes(tmp_path):
    out = tmp_path / "db"
    proc = _start_build_and_wait_for_chunks(out, 2, quiet=False)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal sends to the whole group
    _, err = proc.communicate(timeout=30)
    assert proc.returncode != 0 and "KeyboardInterrupt" in err
    assert "interrupted" in err and "resume" in err
    deadline = time.monotonic() + 10.0
    while _group_alive(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _group_alive(proc.pid), "pool workers survived the interrupted build"
    assert database_info(out)["complete"] is False
    plan = ToyPlan(n_tasks=30)
    report = build_database(plan, out, workers=2, quiet=True)
    assert report.chunks_skipped >= 2 and report.complete
    pd.testing.assert_frame_equal(load_records(out), direct_table(plan))


def test_leftover_tmp_files_are_ignored_by_readers_and_removed_on_rerun(tmp_path):
    plan = ToyPlan(n_tasks=5)
    build_database(plan, tmp_path / "db", workers=1, chunk_size=2, quiet=True)
    leftover = tmp_path / "db" / "data" / ".part-00001.parquet.abc123.tmp"
    leftover.write_bytes(b"half a parquet file")
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "db" / "data"), direct_table(plan))
    report = build_database(plan, tmp_path / "db", workers=1, quiet=True)
    assert report.already_complete and not leftover.exists()


def test_a_damaged_or_foreign_chunk_is_recomputed(tmp_path):
    plan = ToyPlan(n_tasks=6)
    build_database(plan, tmp_path / "a", workers=1, chunk_size=2, quiet=True)
    build_database(
        replace(plan, master_seed=1), tmp_path / "b", workers=1, chunk_size=2, quiet=True
    )
    data = tmp_path / "a" / "data"
    (data / "part-00000.parquet").write_bytes(b"not parquet")
    os.replace(tmp_path / "b" / "data" / "part-00002.parquet", data / "part-00002.parquet")
    report = build_database(plan, tmp_path / "a", workers=1, quiet=True)
    assert report.chunks_written == 2 and report.chunks_skipped == 1
    pd.testing.assert_frame_equal(load_records(tmp_path / "a"), direct_table(plan))


def test_foreign_files_in_data_and_a_changed_chunk_size_are_refused(tmp_path):
    plan = ToyPlan(n_tasks=6)
    with pytest.raises(TaskError):
        build_database(
            replace(plan, fail_at=5), tmp_path / "db", workers=1, chunk_size=2, quiet=True
        )
    with pytest.raises(InputError, match="chunk size"):
        build_database(plan, tmp_path / "db", workers=1, chunk_size=3, quiet=True)
    (tmp_path / "db" / "data" / "extra.parquet").write_bytes(b"")
    with pytest.raises(InputError, match="extra.parquet"):
        build_database(plan, tmp_path / "db", workers=1, quiet=True)


# --------------------------------------------------------------------------------------------
# executors
# --------------------------------------------------------------------------------------------
def test_make_executor_choices_and_bad_values():
    assert isinstance(make_executor(workers=1), InProcessExecutor)
    assert isinstance(make_executor(workers=3), LocalPoolExecutor)
    assert isinstance(make_executor(scheduler="tcp://10.0.0.1:8786"), DaskExecutor)
    for kwargs in ({"workers": 0}, {"workers": 2.5}, {"workers": 2, "scheduler": "tcp://h:1"}):
        with pytest.raises(InputError):
            make_executor(**kwargs)
    with pytest.raises(InputError, match="scheduler"):
        make_executor(scheduler="localhost:8786")


def test_unreachable_scheduler_is_a_clear_input_error():
    executor = DaskExecutor("tcp://127.0.0.1:9", timeout_s=1.0)
    with pytest.raises(InputError, match="could not connect"):
        list(executor.run(ToyPlan(n_tasks=1), [ChunkSpec(0, 0, 1)]))


def test_dask_cluster_build_equals_local_build(tmp_path, dask_cluster):
    plan = ToyPlan(n_tasks=14)
    local = build_database(plan, tmp_path / "local", workers=2, chunk_size=3, quiet=True)
    remote = build_database(plan, tmp_path / "dask", scheduler=dask_cluster, quiet=True)
    assert remote.executor == f"dask {dask_cluster}" and remote.complete
    assert remote.n_records == local.n_records
    pd.testing.assert_frame_equal(load_records(tmp_path / "dask"), load_records(tmp_path / "local"))


def test_dask_retries_the_chunk_of_a_lost_worker(tmp_path, dask_cluster):
    plan = ToyPlan(n_tasks=8)
    marker = tmp_path / "crashed"
    crashing = replace(plan, crash_at=5, crash_marker=str(marker))
    report = build_database(
        crashing, tmp_path / "db", scheduler=dask_cluster, chunk_size=2, quiet=True
    )
    assert marker.exists()  # a worker process did die
    assert report.complete and report.chunks_written == 4
    pd.testing.assert_frame_equal(load_records(tmp_path / "db"), direct_table(plan))


def test_a_failing_task_on_dask_surfaces_as_task_error(tmp_path, dask_cluster):
    with pytest.raises(TaskError, match="task 2"):
        build_database(ToyPlan(n_tasks=4, fail_at=2), tmp_path / "db", scheduler=dask_cluster,
                       chunk_size=1, quiet=True)  # fmt: skip
    assert database_info(tmp_path / "db")["complete"] is False
