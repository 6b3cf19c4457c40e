"""The sweep: every unfinished run of an experiment, in parallel processes or on a Dask cluster.

Results come back to this process, which alone writes the run files (:mod:`experiments.runs`),
so a worker that dies cannot leave a corrupt file. A rerun skips finished runs and retries
failed ones. On a local pool, a worker process that dies (killed, out of memory) takes only its
unfinished runs with it: the pool is restarted and they are submitted again, up to
``MAX_RESTARTS`` times in one sweep.

A sweep holds an exclusive lock on its run directory (``.lock``, ``flock``), so a second sweep on
it stops before any work. Workers die with the sweep (a parent-death signal, on Linux), and a
SIGTERM stops the sweep as Ctrl-C does: finished runs are kept and the session is recorded.
"""

from __future__ import annotations

import asyncio
import ctypes
import fcntl
import importlib.util
import json
import multiprocessing
import os
import signal
import socket
import sys
import threading
import weakref
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

from tqdm.auto import tqdm

import solvers
from experiments import runs
from experiments.config import ConfigError, Experiment, RunSpec
from trajopt import blas

MAX_RESTARTS = 3
PR_SET_PDEATHSIG = 1  # prctl option of Linux: a signal for the process when its parent dies


class Terminated(KeyboardInterrupt):
    """A SIGTERM, raised in the sweep's main thread so that it stops like Ctrl-C."""


@dataclass
class Outcome:
    """What a sweep did: counts of runs, failed run ids, whether it was interrupted."""

    run_dir: Path
    total: int
    skipped: int = 0
    done: int = 0
    failed: list[str] = field(default_factory=list)
    interrupted: bool = False
    signal: str | None = None  # "SIGINT" or "SIGTERM" when interrupted


def open_run_dir(experiment: Experiment, out: Path) -> Path:
    """``out/<experiment name>``, created with its manifest and config on first use.

    A directory that holds the results of a different config raises a :class:`ConfigError`
    (results of two configs are never mixed): its manifest names another config, or, without a
    manifest, its ``config.toml`` differs or a run file is not a run of this config. Call it
    under :func:`locked`: it removes the temporary files of interrupted writes.
    """
    run_dir = make_dir(out, experiment.name)
    manifest = run_dir / "manifest.json"
    if manifest.is_file():
        if runs.read_json(manifest).get("config_digest") != experiment.digest:
            raise ConfigError(f"{run_dir}: holds the runs of a different version of "
                              f"{experiment.path.name}; pass another --out or remove it")
    else:
        config = run_dir / "config.toml"
        if config.is_file() and config.read_text() != experiment.text:
            raise ConfigError(f"{run_dir}: has no manifest and its config.toml differs from "
                              f"{experiment.path.name}; pass another --out or remove it")
        stray = runs.foreign(run_dir, experiment.runs)
        if stray is not None:
            raise ConfigError(f"{stray}: not a run of {experiment.path.name} as it is now, and "
                              f"{run_dir} has no manifest; pass another --out or remove it")
        config.write_text(experiment.text)
        runs.write_json(manifest, {
            "experiment": experiment.name, "description": experiment.description,
            "config_digest": experiment.digest, "runs": len(experiment.runs),
            "run_ids": [spec.id for spec in experiment.runs],
            "created": runs.now(), "versions": runs.versions(), "sessions": []})
    for stale in [*(run_dir / "runs").glob(".*.tmp"), *run_dir.glob(".*.tmp")]:
        stale.unlink(missing_ok=True)
    return run_dir


def make_dir(out: Path, name: str) -> Path:
    """``out/name``, created; a ValueError naming ``out`` when that is impossible."""
    run_dir = Path(out) / name
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        probe = run_dir / f".write-test.{os.getpid()}.tmp"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as error:
        raise ValueError(f"--out {out}: cannot write the run directory {run_dir}: "
                         f"{error.strerror or error}") from None
    return run_dir


@contextmanager
def locked(run_dir: Path) -> Iterator[None]:
    """Hold the exclusive lock of ``run_dir``; a ValueError if another sweep holds it."""
    handle = open(run_dir / ".lock", "a+")  # held for the whole sweep
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "?"
            raise ValueError(f"{run_dir}: another `trajopt run` (pid {holder}) is writing to "
                             "this run directory; wait for it or pass another --out") from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        yield
    finally:
        handle.close()  # releases the lock


def check_scheduler(address: str, timeout: float = 5.0) -> None:
    """A ValueError naming ``--scheduler`` unless a Dask scheduler answers at ``address``
    within ``timeout`` seconds: a TCP connection opens (Dask itself retries a dead address for
    30 s, then prints a traceback) and the server calls itself a scheduler (another kind of
    server would leave the sweep waiting without a word)."""
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        host, port = None, None
    if parts.scheme not in ("tcp", "tls") or not host or port is None:
        raise ValueError(f"--scheduler {address!r}: expected tcp://host:port")
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as error:
        raise ValueError(f"--scheduler {address}: no scheduler answers there "
                         f"({error.strerror or error})") from None
    url = f"{parts.scheme}://{host}:{port}"
    try:
        kind = asyncio.run(asyncio.wait_for(_identity(url, timeout), timeout)).get("type")
    except (OSError, TimeoutError, ValueError, TypeError, AttributeError) as error:
        kind = f"no Dask answer ({type(error).__name__}{': ' if str(error) else ''}{error})"
    if kind != "Scheduler":
        raise ValueError(f"--scheduler {address}: something listens there, but it is not a "
                         f"Dask scheduler: {kind} within {timeout:g} s")


async def _identity(url: str, timeout: float) -> dict:
    """What a Dask server at ``url`` says it is (``{"type": "Scheduler", ...}``)."""
    from distributed.comm import connect

    comm = await connect(url, timeout=timeout)
    try:
        await comm.write({"op": "identity"})
        return await comm.read()
    finally:
        comm.abort()


@contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """Turn a SIGTERM into :class:`Terminated` while the sweep runs (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, frame):
        raise Terminated

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def _signals_held(reraise: bool = True) -> Iterator[list[int]]:
    """SIGINT and SIGTERM held while files are written (main thread only), and with
    ``reraise`` raised as KeyboardInterrupt or :class:`Terminated` once they are complete (an
    interrupt inside numpy's zip writer left the zip half closed, and its ValueError then took
    the place of the interrupt); yields the signals caught."""
    caught: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield caught
        return
    previous = {s: signal.signal(s, lambda signum, frame: caught.append(signum))
                for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield caught
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if caught and reraise:
        raise Terminated if caught[0] == signal.SIGTERM else KeyboardInterrupt


def sweep(experiment: Experiment, out: Path, jobs: int | None = None,
          scheduler: str | None = None, progress: bool = True,
          solvers: list[str] | None = None) -> Outcome:
    """Run every unfinished run of ``experiment`` into ``out/<name>``.

    Args:
        jobs: parallel worker processes (default: the number of CPUs); ignored with a scheduler.
        scheduler: address of a Dask scheduler (``tcp://host:8786``) to run on instead.
        progress: show progress bars (runs done, ETA).
        solvers: only the runs of these solver labels (default: all); the others' records stay
            as they are, for redoing the rows that a change of one solver moved.
    """
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs!r}")
    labels = list(dict.fromkeys(spec.solver for spec in experiment.runs))
    for label in solvers or ():
        if label not in labels:
            raise ValueError(f"solver {label!r} is not a solver label of experiment "
                             f"{experiment.name!r} (its labels: {', '.join(labels)})")
    if scheduler is not None and importlib.util.find_spec("distributed") is None:
        raise ImportError('a scheduler needs Dask: pip install -e ".[dask]"')
    if scheduler is not None:
        check_scheduler(scheduler)
    run_dir = make_dir(out, experiment.name)
    with locked(run_dir), _sigterm_interrupts():
        return _sweep(experiment, out, jobs, scheduler, progress, solvers)


def _sweep(experiment: Experiment, out: Path, jobs: int, scheduler: str | None,
           progress: bool, solvers: list[str] | None = None) -> Outcome:
    run_dir = open_run_dir(experiment, out)
    done = runs.finished(run_dir)
    chosen = [spec for spec in experiment.runs if not solvers or spec.solver in solvers]
    pending = [spec for spec in chosen if spec.id not in done]
    outcome = Outcome(run_dir, len(chosen), skipped=len(chosen) - len(pending))
    session = {"started": runs.now(), "jobs": None if scheduler else jobs,
               "scheduler": scheduler, "versions": runs.versions()}
    bar = tqdm(total=len(pending), desc=experiment.name, unit="run", disable=not progress,
               dynamic_ncols=True)

    code = {k: session["versions"][k] for k in ("commit", "dirty")}
    other = sorted({str((r.get("code") or {}).get("commit")) for r in done.values()}
                   - {str(code["commit"])})
    if other:
        tqdm.write(f"note: finished runs in {run_dir} were made by other code (commit "
                   f"{', '.join(other)}; this is {code['commit']}); they are kept, and the "
                   "tables mix both: pass another --out to redo them all", file=sys.stderr)

    def keep(record: dict, arrays: dict) -> None:
        record = {**record, "code": code, "config_digest": experiment.digest}
        with _signals_held():
            runs.store(run_dir, record, arrays)
        if record["state"] == "done":
            outcome.done += 1
        else:
            outcome.failed.append(record["id"])
            last = record.get("error", "").strip().splitlines()[-1:] or ["?"]
            bar.write(f"run {record['id']} failed: {last[0]}", file=sys.stderr)
        bar.set_postfix(failed=len(outcome.failed), refresh=False)
        bar.update()

    try:
        if pending:
            threads = 1 if scheduler else max(1, (os.cpu_count() or 1) // jobs)
            if scheduler:
                _on_dask(scheduler, pending, experiment.name, threads, keep, progress)
            else:
                _on_processes(jobs, pending, experiment.name, threads, keep, progress)
    except KeyboardInterrupt as stop:
        outcome.interrupted = True
        outcome.signal = "SIGTERM" if isinstance(stop, Terminated) else "SIGINT"
    finally:
        bar.close()
        with _signals_held(reraise=False) as caught:  # the session's record, whole
            session.update(finished=runs.now(), done=outcome.done, failed=len(outcome.failed),
                           interrupted=outcome.interrupted, signal=outcome.signal)
            manifest = runs.read_json(run_dir / "manifest.json")
            manifest["sessions"].append(session)
            runs.write_json(run_dir / "manifest.json", manifest)
        if caught and not outcome.interrupted:  # a signal at the very end: the sweep is done
            outcome.interrupted, outcome.signal = True, signal.Signals(caught[0]).name
    return outcome


def preparations(pending: list[RunSpec]) -> list[tuple[tuple[str, dict, list[dict], bool],
                                                         list[RunSpec]]]:
    """Per scenario (with options) of the pending runs: what to build (the scenario, its options,
    the IPOPT settings that need building, whether a swarm uses the exact Jacobian), and the runs
    that need it."""
    needs: dict[str, tuple[list, list[RunSpec]]] = {}
    for spec in pending:
        key = json.dumps([spec.scenario, spec.scenario_options], sort_keys=True)
        build, specs = needs.setdefault(key, ([spec.scenario, spec.scenario_options, [], False],
                                              []))
        specs.append(spec)
        settings = _ipopt_options(spec)
        if settings is not None and settings.compiled:
            ipopt = {"hessian": settings.hessian}
            if ipopt not in build[2]:
                build[2].append(ipopt)
        build[3] = build[3] or _swarm_uses_jacobian(spec)
    return [(tuple(build), specs) for build, specs in needs.values()]


def _ipopt_options(spec: RunSpec) -> solvers.ipopt.IpoptOptions | None:
    """The options of the run's IPOPT (an Ipopt, or a Hybrid's stage, with their defaults), or
    None for a run without one."""
    if spec.solver_type == "Ipopt":
        return solvers.Ipopt(**spec.solver_options).options
    if spec.solver_type == "Hybrid":
        return solvers.Hybrid(ipopt=spec.solver_options.get("ipopt")).ipopt.options
    return None


def _swarm_uses_jacobian(spec: RunSpec) -> bool:
    """Whether the run's swarm (a ConstrainedPSO, or a Hybrid's) repairs or polishes with the
    problem's exact Jacobian."""
    if spec.solver_type not in ("ConstrainedPSO", "Hybrid"):
        return False
    options = spec.solver_options if spec.solver_type == "ConstrainedPSO" else \
        spec.solver_options.get("pso", {})
    o = solvers.ConstrainedPSO(**options).options
    return bool(o.exact_jacobian and (o.repair or o.local_search))


def _on_processes(jobs: int, pending: list[RunSpec], name: str, threads: int,
                  keep: Callable, progress: bool) -> None:
    context = _Workers()
    todo = {spec.id: spec for spec in pending}
    restarts = 0
    while todo:
        pool = ProcessPoolExecutor(max_workers=min(jobs, len(todo)), mp_context=context,
                                   initializer=_worker_start, initargs=(os.getpid(),))
        try:
            builds = {pool.submit(runs.prepare, *build, threads): specs
                      for build, specs in preparations(list(todo.values()))}
            futures = {}
            for future in tqdm(as_completed(builds), total=len(builds), desc="building kernels",
                               unit="scenario", disable=not progress, leave=False):
                future.result()  # a scenario's runs start while the others' kernels build
                futures.update({pool.submit(runs.execute, spec, name, threads): spec.id
                                for spec in builds[future]})
            for future in as_completed(futures):
                record, arrays = future.result()
                keep(record, arrays)
                del todo[futures[future]]
        except BrokenProcessPool:
            restarts += 1
            if restarts > MAX_RESTARTS:
                raise RuntimeError(f"worker processes died {restarts} times; the finished runs "
                                   "are kept, run again to resume") from None
            tqdm.write(f"a worker process died; restarting the pool for {len(todo)} "
                       "unfinished runs", file=sys.stderr)
        except BaseException:
            context.terminate()
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def _worker_start(parent: int) -> None:
    """Workers leave Ctrl-C to the parent, which stops them (no tracebacks from each one), and
    die with the parent: Linux sends them SIGKILL when it exits, however it ends."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)


_STARTED: weakref.WeakSet = weakref.WeakSet()  # the sweeps' worker processes


class _WorkerProcess(multiprocessing.context.SpawnProcess):
    """A sweep's worker: a spawned process that the sweep can find again to stop it."""

    def start(self) -> None:
        super().start()
        _STARTED.add(self)


class _Workers(multiprocessing.context.SpawnContext):
    """The spawn context of a sweep's pool, whose processes the sweep can stop at once (an
    interrupt should not wait for running solves)."""

    Process = _WorkerProcess

    def terminate(self) -> None:
        """Stop every sweep worker of this process that still runs."""
        for process in list(_STARTED):
            if process.is_alive():
                process.terminate()


def _check_workers_blas(states: dict[str, dict]) -> None:
    """A ValueError naming the Dask workers whose numpy runs other OpenBLAS kernels than the
    pinned ones (``dask worker`` loads numpy before trajopt can pin them): their runs would not
    be the bits of a local run."""
    unpinned = {worker: sorted({str(lib["architecture"]) for lib in state["libraries"]})
                for worker, state in states.items() if not state["pinned"]}
    if unpinned:
        raise ValueError(f"--scheduler: the Dask workers {unpinned} run other OpenBLAS kernels "
                         f"than {blas.CORETYPE}; start them with "
                         f"OPENBLAS_CORETYPE={blas.CORETYPE} in their environment")


def _on_dask(address: str, pending: list[RunSpec], name: str, threads: int, keep: Callable,
             progress: bool) -> None:
    from distributed import Client
    from distributed import as_completed as dask_completed

    with Client(address, set_as_default=False) as client:
        _check_workers_blas(client.run(blas.state))
        builds = [client.submit(runs.prepare, *build, threads, pure=False)
                  for build, _ in preparations(pending)]
        client.gather(builds)
        futures = {client.submit(runs.execute, spec, name, threads, pure=False): spec
                   for spec in pending}
        try:
            for future in dask_completed(list(futures), loop=client.loop):
                try:
                    record, arrays = future.result()
                except Exception as error:  # noqa: BLE001 (e.g. KilledWorker: record, go on)
                    spec = futures[future]
                    record = {"id": spec.id, "experiment": name, "scenario": spec.scenario,
                              "scenario_options": spec.scenario_options, "solver": spec.solver,
                              "solver_type": spec.solver_type,
                              "solver_options": spec.solver_options, "seed": spec.seed,
                              "state": "failed", "error": f"{type(error).__name__}: {error}"}
                    arrays = {}
                keep(record, arrays)
        except BaseException:
            client.cancel(list(futures))
            raise
