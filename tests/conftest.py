"""Fixtures shared by several test modules."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

import pcm_phm
from pcm_phm.cli import main

# tests/plugins/ holds plug-in modules that register toys when imported (tests/test_plugins.py
# imports them, and removes them after): the doctest collection must not import them
collect_ignore = ["plugins"]


@pytest.fixture(scope="session")
def quick_study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A quick study folder (``pcm-phm study --quick``, about 30 s), built once per session:
    tests/test_study.py checks it, tests/test_maintenance_cli.py reads its fleets."""
    out = tmp_path_factory.mktemp("study") / "out"
    assert main(["study", "--quick", "--out", str(out), "--quiet", "--workers", "2"]) == 0
    return out


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A real ``dask scheduler`` and two single-threaded worker processes on 127.0.0.1, importing
    this checkout's pcm_phm; yields the scheduler's address (tests/test_campaigns_engine.py,
    tests/test_station_dask.py)."""
    dask = Path(sys.executable).with_name("dask")
    if not dask.exists():
        pytest.skip(f"no dask executable beside {sys.executable}")
    folder = tmp_path_factory.mktemp("dask")
    scheduler_file = folder / "scheduler.json"
    log = open(folder / "cluster.log", "wb")  # noqa: SIM115 - closed in the finaliser
    src = str(Path(pcm_phm.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    procs: list[subprocess.Popen[bytes]] = []

    def start(*args: str) -> None:
        procs.append(subprocess.Popen([str(dask), *args], stdout=log, stderr=subprocess.STDOUT,
                                      start_new_session=True, env=env))  # fmt: skip

    try:
        start("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
              "--scheduler-file", str(scheduler_file))  # fmt: skip
        deadline = time.monotonic() + 60.0
        address = None
        while address is None and time.monotonic() < deadline:
            try:  # the scheduler may still be writing the file
                address = json.loads(scheduler_file.read_text())["address"]
            except (FileNotFoundError, json.JSONDecodeError, KeyError):
                time.sleep(0.1)
        assert address is not None, "the dask scheduler did not start"
        start("worker", address, "--host", "127.0.0.1", "--nworkers", "2", "--nthreads", "1",
              "--no-dashboard", "--memory-limit", "0", "--local-directory", str(folder))  # fmt: skip
        from distributed import Client

        with Client(address, timeout=30, set_as_default=False) as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for proc in reversed(procs):  # workers first, then the scheduler
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=5)
        log.close()
