"""The sweep: every unfinished run of an experiment, in parallel processes or on a Dask cluster.

Results come back to this process, which alone writes the run files (:mod:`experiments.runs`),
so a worker that dies cannot leave a corrupt file. A rerun skips finished runs and retries
failed ones. On a local pool, a worker process that dies (killed, out of memory) takes only its
unfinished runs with it: the pool is restarted and they are submitted again, up to
``MAX_RESTARTS`` times in one sweep.
"""

from __future__ import annotations

import importlib.util
import json
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

from tqdm.auto import tqdm

from experiments import runs
from experiments.config import ConfigError, Experiment, RunSpec

MAX_RESTARTS = 3


@dataclass
class Outcome:
    """What a sweep did: counts of runs, failed run ids, whether it was interrupted."""

    run_dir: Path
    total: int
    skipped: int = 0
    done: int = 0
    failed: list[str] = field(default_factory=list)
    interrupted: bool = False


def open_run_dir(experiment: Experiment, out: Path) -> Path:
    """``out/<experiment name>``, created with its manifest and config on first use.

    A directory that holds the results of a different config raises a :class:`ConfigError`
    (results of two configs are never mixed).
    """
    run_dir = Path(out) / experiment.name
    manifest = run_dir / "manifest.json"
    if manifest.is_file():
        digest = json.loads(manifest.read_text()).get("config_digest")
        if digest != experiment.digest:
            raise ConfigError(f"{run_dir}: holds the runs of a different version of "
                              f"{experiment.path.name}; pass another --out or remove it")
    else:
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "config.toml").write_text(experiment.text)
        runs.write_json(run_dir / "manifest.json", {
            "experiment": experiment.name, "description": experiment.description,
            "config_digest": experiment.digest, "runs": len(experiment.runs),
            "created": runs.now(), "versions": runs.versions(), "sessions": []})
    for stale in (run_dir / "runs").glob(".*.tmp"):
        stale.unlink(missing_ok=True)
    return run_dir


def sweep(experiment: Experiment, out: Path, jobs: int | None = None,
          scheduler: str | None = None, progress: bool = True) -> Outcome:
    """Run every unfinished run of ``experiment`` into ``out/<name>``.

    Args:
        jobs: parallel worker processes (default: the number of CPUs); ignored with a scheduler.
        scheduler: address of a Dask scheduler (``tcp://host:8786``) to run on instead.
        progress: show progress bars (runs done, ETA).
    """
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs!r}")
    if scheduler is not None and importlib.util.find_spec("distributed") is None:
        raise ImportError('a scheduler needs Dask: pip install -e ".[dask]"')
    run_dir = open_run_dir(experiment, out)
    done = runs.finished(run_dir)
    pending = [spec for spec in experiment.runs if spec.id not in done]
    outcome = Outcome(run_dir, len(experiment.runs), skipped=len(experiment.runs) - len(pending))
    session = {"started": runs.now(), "jobs": None if scheduler else jobs,
               "scheduler": scheduler, "versions": runs.versions()}
    bar = tqdm(total=len(pending), desc=experiment.name, unit="run", disable=not progress,
               dynamic_ncols=True)

    def keep(record: dict, arrays: dict) -> None:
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
    except KeyboardInterrupt:
        outcome.interrupted = True
    finally:
        bar.close()
        session.update(finished=runs.now(), done=outcome.done, failed=len(outcome.failed),
                       interrupted=outcome.interrupted)
        manifest = json.loads((run_dir / "manifest.json").read_text())
        manifest["sessions"].append(session)
        runs.write_json(run_dir / "manifest.json", manifest)
    return outcome


def _preparations(pending: list[RunSpec]) -> list[tuple[str, dict, list[dict]]]:
    """Per scenario (with options) of the pending runs: the IPOPT settings that need building."""
    needs: dict[str, tuple[str, dict, list[dict]]] = {}
    for spec in pending:
        key = json.dumps([spec.scenario, spec.scenario_options], sort_keys=True)
        entry = needs.setdefault(key, (spec.scenario, spec.scenario_options, []))
        settings = spec.solver_options if spec.solver_type == "Ipopt" else \
            spec.solver_options.get("ipopt", {}) if spec.solver_type == "Hybrid" else None
        if settings is not None and settings.get("compiled", True):
            build = {"hessian": settings.get("hessian", "exact")}
            if build not in entry[2]:
                entry[2].append(build)
    return list(needs.values())


def _on_processes(jobs: int, pending: list[RunSpec], name: str, threads: int,
                  keep: Callable, progress: bool) -> None:
    context = multiprocessing.get_context("spawn")
    todo = {spec.id: spec for spec in pending}
    restarts = 0
    while todo:
        pool = ProcessPoolExecutor(max_workers=min(jobs, len(todo)), mp_context=context,
                                   initializer=_ignore_interrupts)
        try:
            builds = [pool.submit(runs.prepare, *p, threads)
                      for p in _preparations(list(todo.values()))]
            for future in tqdm(as_completed(builds), total=len(builds), desc="building kernels",
                               unit="scenario", disable=not progress, leave=False):
                future.result()
            futures = {pool.submit(runs.execute, spec, name, threads): spec.id
                       for spec in todo.values()}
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
            _terminate(pool)
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def _ignore_interrupts() -> None:
    """Workers leave Ctrl-C to the parent, which stops them; no tracebacks from each one."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Stop the workers now (an interrupt should not wait for running solves)."""
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.terminate()


def _on_dask(address: str, pending: list[RunSpec], name: str, threads: int, keep: Callable,
             progress: bool) -> None:
    from distributed import Client
    from distributed import as_completed as dask_completed

    with Client(address, set_as_default=False) as client:
        builds = [client.submit(runs.prepare, *p, threads, pure=False)
                  for p in _preparations(pending)]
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
                              "solver": spec.solver, "seed": spec.seed, "state": "failed",
                              "error": f"{type(error).__name__}: {error}"}
                    arrays = {}
                keep(record, arrays)
        except BaseException:
            client.cancel(list(futures))
            raise
