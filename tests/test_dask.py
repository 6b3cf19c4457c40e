"""A sweep on a real Dask scheduler and a default, multi-threaded ``dask worker`` (separate
processes, as users start them): the worker is killed midway and another one started; every run
is done once and equals the local run bit for bit."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_experiments import ROOT, wait_for_runs, write

from experiments import config, runs, sweep
from trajopt import cpu

pytest.importorskip("distributed")
DASK = Path(sys.executable).with_name("dask")

CONFIG = """
name = "threaded"
seeds = 4
[scenarios.planar_reach]
[scenarios.single_arm_reach]
[solvers.PSO]
type = "ConstrainedPSO"
max_iterations = 200
[solvers.IPOPT]
type = "Ipopt"
seeds = [0]
compiled = false
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(log: Path, *args: str, **env: str) -> subprocess.Popen:
    with open(log, "w") as stderr:
        return subprocess.Popen([str(DASK), *args], cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=stderr, start_new_session=True,
                                env={**os.environ, **env})


CRASHES = ("Segmentation", "signal 11", "SIGSEGV", "double free", "corrupted", "core dumped",
           "died", "restarting", "Restarting")


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
    process.wait(timeout=30)


def _wait_for_port(port: int, timeout: float = 60) -> None:
    end = time.monotonic() + timeout
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return
        except OSError:
            assert time.monotonic() < end, "the scheduler did not start"
            time.sleep(0.2)


@pytest.mark.skipif(not DASK.exists(), reason="no dask command next to this Python")
def test_a_default_threaded_worker_killed_midway_loses_and_repeats_no_run(tmp_path):
    path = write(tmp_path, CONFIG)
    local = sweep.sweep(config.load(path), tmp_path / "local", jobs=2, progress=False)
    assert local.done == 10 and not local.failed
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = _start(tmp_path / "scheduler.log", "scheduler", "--host", "127.0.0.1",
                       "--port", str(port), "--no-dashboard")
    workers = []
    try:
        _wait_for_port(port)
        logs = [tmp_path / "worker0.log", tmp_path / "worker1.log"]
        workers.append(_start(logs[0], "worker", address, "--no-dashboard"))  # default threads
        run = subprocess.Popen([sys.executable, "-m", "experiments.cli", "run", str(path),
                                "--out", str(tmp_path / "dask"), "--scheduler", address,
                                "--no-figures", "--quiet"], cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
        run_dir = tmp_path / "dask" / "threaded"
        wait_for_runs(run_dir, 3, run)
        _stop(workers[0])  # kill -9 mid-sweep
        workers.append(_start(logs[1], "worker", address, "--no-dashboard"))
        out, err = run.communicate(timeout=600)
        assert run.returncode == 0, err[-3000:]
    finally:
        for process in [*workers, scheduler]:
            _stop(process)
    for log in logs:  # no worker process crashed (a nanny restarts it, and the run is retried)
        crashed = [line for line in log.read_text().splitlines()
                   if any(word in line for word in CRASHES)]
        assert not crashed, crashed
    assert "failed" not in err
    mine, theirs = runs.finished(local.run_dir), runs.finished(run_dir)
    assert set(mine) == set(theirs) and len(theirs) == 10
    assert sorted(p.stem for p in (run_dir / "runs").glob("*.json")) == sorted(mine)
    for run_id in mine:
        assert theirs[run_id]["state"] == "done"
        np.testing.assert_equal(theirs[run_id]["metrics"], mine[run_id]["metrics"])
        np.testing.assert_array_equal(runs.arrays_of(local.run_dir, run_id)["x"],
                                      runs.arrays_of(run_dir, run_id)["x"])


@pytest.mark.skipif(not DASK.exists(), reason="no dask command next to this Python")
def test_a_worker_whose_numpy_runs_other_kernels_is_named_before_any_run(tmp_path):
    """``dask worker`` loads numpy before trajopt can pin its kernels; a worker started where
    OpenBLAS picks others (simulated: OPENBLAS_CORETYPE=Sandybridge) would not give a local
    run's bits, so the sweep names it and how to start it, and runs nothing."""
    if not {"avx2", "fma"} <= cpu.features():
        pytest.skip("the kernels are pinned only with AVX2 and FMA")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = _start(tmp_path / "scheduler.log", "scheduler", "--host", "127.0.0.1",
                       "--port", str(port), "--no-dashboard")
    worker = None
    try:
        _wait_for_port(port)
        worker = _start(tmp_path / "worker.log", "worker", address, "--no-dashboard",
                        OPENBLAS_CORETYPE="Sandybridge")
        end = time.monotonic() + 60
        while "Registered to" not in (tmp_path / "worker.log").read_text():
            assert time.monotonic() < end, "the worker did not register"
            time.sleep(0.2)
        run = subprocess.run([sys.executable, "-m", "experiments.cli", "run",
                              str(write(tmp_path, CONFIG)), "--out", str(tmp_path / "dask"),
                              "--scheduler", address, "--no-figures", "--quiet"], cwd=ROOT,
                             capture_output=True, text=True, timeout=300)
    finally:
        for process in [p for p in (worker, scheduler) if p is not None]:
            _stop(process)
    assert run.returncode == 2, run.stderr
    assert "OPENBLAS_CORETYPE=Haswell" in run.stderr and "Sandybridge" in run.stderr
    assert not list((tmp_path / "dask" / "threaded" / "runs").glob("*.json"))
