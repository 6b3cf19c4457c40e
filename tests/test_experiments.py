"""The experiment harness: configs, the runner (resume, interruption, failures), Dask, tables,
figures and the command line, end to end on tiny configs."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import problems
from experiments import cli, config, runs, sweep
from experiments.config import ConfigError, Experiment, RunSpec
from experiments.figures import NAMES
from solvers import ConstrainedPSO

ROOT = Path(__file__).resolve().parent.parent
DEG = np.pi / 180

TINY = """
name = "tiny"
description = "two small scenarios, three solvers"
seeds = 2

[scenarios.planar_reach]
[scenarios.single_arm_reach]

[solvers.PSO]
type = "ConstrainedPSO"
max_iterations = 15

[solvers.IPOPT]
type = "Ipopt"
seeds = [0]
compiled = false
max_iterations = 15

[solvers.Hybrid]
type = "Hybrid"
seeds = [1]
pso = { max_iterations = 10 }
ipopt = { compiled = false, max_iterations = 10 }
"""

# a sweep long enough to interrupt: 12 runs of about a second each
SLOW = """
name = "slow"
seeds = 12

[scenarios.single_arm_reach]

[solvers.PSO]
type = "ConstrainedPSO"
max_iterations = 120
"""


def write(tmp_path: Path, text: str, name: str = "exp.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def trajopt(*args: str, **kwargs) -> subprocess.CompletedProcess:
    """The command line in a fresh interpreter, as a user runs it."""
    return subprocess.run([sys.executable, "-m", "experiments.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, **kwargs)


# -- configs ----------------------------------------------------------------------------------


@pytest.mark.parametrize(("body", "field"), [
    ('seeds = 1\n[scenarios.moon_reach]\n[solvers.P]\ntype = "ConstrainedPSO"\n',
     "scenarios.moon_reach"),
    ('[scenarios.planar_reach]\n[solvers.P]\ntype = "Simplex"\n', "solvers.P.type"),
    ('[scenarios.planar_reach]\n[solvers.P]\ntype = "ConstrainedPSO"\nmax_iteration = 5\n',
     "max_iteration"),
    ('[scenarios.planar_reach]\n[solvers.P]\ntype = "ConstrainedPSO"\nswarm_size = "ten"\n',
     "swarm_size"),
    ('[scenarios.planar_reach]\n[solvers.P]\ntype = "ConstrainedPSO"\nmax_evaluations = -5\n',
     "max_evaluations"),
    ('[scenarios.planar_reach]\nsteps = 0\n[solvers.P]\ntype = "ConstrainedPSO"\n',
     "scenarios.planar_reach"),
    ('[scenarios.planar_reach]\n[solvers.H]\ntype = "Hybrid"\nipopt = { tol = -1.0 }\n',
     "solvers.H"),
    ('seeds = -2\n[scenarios.planar_reach]\n[solvers.P]\ntype = "ConstrainedPSO"\n', "seeds"),
    ('budget = 3\n[scenarios.planar_reach]\n[solvers.P]\ntype = "ConstrainedPSO"\n', "budget"),
    ('[scenarios.planar_reach]\n[solvers.P]\ntype = "ConstrainedPSO"\nprogress = true\n',
     "solvers.P.progress"),
    ("[scenarios.planar_reach]\n", "solvers"),
    ("[scenarios.planar_reach\n", "invalid TOML"),
])
def test_bad_config_names_file_and_field_and_starts_nothing(tmp_path, capsys, body, field):
    path = write(tmp_path, body, "bad.toml")
    out = tmp_path / "out"
    assert cli.main(["run", str(path), "--out", str(out)]) == cli.EXIT_USAGE
    error = capsys.readouterr().err
    assert "bad.toml" in error and field in error, error
    assert not out.exists()


def test_missing_config_file_exits_nonzero_from_the_command_line(tmp_path):
    done = trajopt("run", str(tmp_path / "nowhere.toml"), "--out", str(tmp_path / "out"))
    assert done.returncode == cli.EXIT_USAGE
    assert "nowhere.toml" in done.stderr and "paper-quick" in done.stderr  # lists the bundled
    assert not (tmp_path / "out").exists()


def test_bundled_configs_load_with_the_scenarios_of_the_paper():
    quick, paper = config.load("paper-quick"), config.load("paper")
    expected = {"dual_arm_reach", "dual_arm_reactionless", "dual_arm_capture",
                "dual_arm_capture_tumbling", "single_arm_reach"}
    for experiment in (quick, paper):
        assert {r.scenario for r in experiment.runs} == expected
        assert {r.solver_type for r in experiment.runs} == {"ConstrainedPSO", "Ipopt", "Hybrid"}
    options = {r.solver: r.solver_options for r in paper.runs}
    assert options["PSO-paper"]["max_iterations"] == 300  # 40 × 300 = the paper's 12,000
    assert options["PSO-paper"]["preset"] == "paper"
    assert options["PSO"]["max_evaluations"] == 12_000
    assert options["Hybrid"]["pso"] == {"max_evaluations": 12_000}  # not the Hybrid's default
    assert len({r.id for r in paper.runs}) == len(paper.runs)


def test_a_run_directory_belongs_to_one_config(tmp_path):
    first = config.load(write(tmp_path, TINY))
    sweep.open_run_dir(first, tmp_path / "out")
    changed = config.load(write(tmp_path, TINY.replace("= 15", "= 16")))
    with pytest.raises(ConfigError, match="different version"):
        sweep.open_run_dir(changed, tmp_path / "out")


# -- the runner -------------------------------------------------------------------------------


def test_build_step_compiles_the_jacobian_only_for_swarms_that_use_it(tmp_path):
    """A swarm that repairs and polishes with the exact Jacobian has its kernel built once
    before the runs; the default swarm (differences), the paper's (no derivatives) and IPOPT
    alone need none."""
    tiny = config.load(write(tmp_path, TINY))
    builds = {build[0]: build for build, _ in sweep.preparations(tiny.runs)}
    assert not builds["planar_reach"][3] and not builds["single_arm_reach"][3]
    assert builds["planar_reach"][2] == []  # the tiny config's IPOPT runs on the VM
    exact = config.load(write(tmp_path, TINY.replace("max_iterations = 15\n",
                                                     "max_iterations = 15\nexact_jacobian = true\n",
                                                     1), "exact.toml"))
    builds = {build[0]: build for build, _ in sweep.preparations(exact.runs)}
    assert builds["planar_reach"][3] and builds["single_arm_reach"][3]
    paper = config.load(write(tmp_path, """
name = "p"
seeds = 1
[scenarios.planar_reach]
[solvers.PSO-paper]
type = "ConstrainedPSO"
preset = "paper"
[solvers.IPOPT]
type = "Ipopt"
""", "p.toml"))
    (build, specs), = sweep.preparations(paper.runs)
    assert build[3] is False and len(specs) == 2


def test_a_failed_run_is_recorded_and_the_sweep_goes_on(tmp_path):
    good = RunSpec("planar_reach", {}, "PSO", "ConstrainedPSO", {"max_iterations": 5}, 0)
    bad = RunSpec("no_such_scenario", {}, "PSO", "ConstrainedPSO", {"max_iterations": 5},
                  0)  # built by hand, past the config checks: fails in the worker
    experiment = Experiment("failing", "", tmp_path / "failing.toml", "x", [bad, good])
    outcome = sweep.sweep(experiment, tmp_path, jobs=1, progress=False)
    assert (outcome.done, outcome.failed) == (1, [bad.id])
    record = json.loads((outcome.run_dir / "runs" / f"{bad.id}.json").read_text())
    assert record["state"] == "failed" and "Traceback" in record["error"]
    assert not (outcome.run_dir / "runs" / f"{bad.id}.npz").exists()
    again = sweep.sweep(experiment, tmp_path, jobs=1, progress=False)
    assert (again.skipped, again.done, again.failed) == (1, 0, [bad.id])  # retried, still fails


def test_a_sweep_of_some_solvers_redoes_their_runs_only(tmp_path):
    """``solvers``: the runs of those labels are done (again, where their arrays were dropped,
    as in results/); the other records stay untouched and the tables use them all."""
    a = RunSpec("planar_reach", {}, "PSO", "ConstrainedPSO", {"max_iterations": 3}, 0)
    b = RunSpec("planar_reach", {}, "other", "ConstrainedPSO", {"max_iterations": 4}, 0)
    experiment = Experiment("some", "", tmp_path / "some.toml", "x", [a, b])
    assert sweep.sweep(experiment, tmp_path, jobs=1, progress=False).done == 2
    run_dir = tmp_path / "some"
    for spec in (a, b):  # the arrays dropped, as results/ keeps the records only
        (run_dir / "runs" / f"{spec.id}.npz").unlink()
    kept = (run_dir / "runs" / f"{b.id}.json").read_bytes()
    outcome = sweep.sweep(experiment, tmp_path, jobs=1, progress=False, solvers=["PSO"])
    assert (outcome.total, outcome.done, outcome.skipped) == (1, 1, 0)
    assert set(runs.finished(run_dir)) == {a.id}
    assert (run_dir / "runs" / f"{b.id}.json").read_bytes() == kept
    assert {r["id"] for r in runs.checked_records(run_dir)[0]} == {a.id, b.id}
    with pytest.raises(ValueError, match="'PSO-paper' is not a solver label.*PSO, other"):
        sweep.sweep(experiment, tmp_path, jobs=1, progress=False, solvers=["PSO-paper"])


def test_unfinished_or_corrupt_run_files_do_not_count_as_finished(tmp_path):
    spec = RunSpec("planar_reach", {}, "PSO", "ConstrainedPSO", {"max_iterations": 3}, 0)
    record, arrays = runs.execute(spec, "e")
    runs.store(tmp_path, record, arrays)
    assert set(runs.finished(tmp_path)) == {spec.id}
    (tmp_path / "runs" / f"{spec.id}.npz").unlink()  # JSON without its arrays
    assert runs.finished(tmp_path) == {}
    runs.store(tmp_path, record, arrays)
    text = (tmp_path / "runs" / f"{spec.id}.json").read_text()
    (tmp_path / "runs" / f"{spec.id}.json").write_text(text[: len(text) // 2])  # truncated
    assert runs.finished(tmp_path) == {}


def _sweep_process(path: Path, out: Path) -> subprocess.Popen:
    """The sweep as a child process that takes Ctrl-C, even where the test runner ignores it (a
    shell's background job does, and Python then keeps SIGINT ignored)."""
    return subprocess.Popen([sys.executable, "-m", "experiments.cli", "run", str(path), "--out",
                             str(out), "--jobs", "2", "--no-figures", "--quiet"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def wait_for_runs(run_dir: Path, count: int, process: subprocess.Popen,
                   timeout: float = 300) -> None:
    end = time.monotonic() + timeout
    while len(list((run_dir / "runs").glob("*.json"))) < count:
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < end, "the sweep made no progress"
        time.sleep(0.1)


def _snapshot(run_dir: Path) -> dict[str, tuple[int, str]]:
    """Finished runs: file modification time and start time of the run."""
    return {i: ((run_dir / "runs" / f"{i}.json").stat().st_mtime_ns, r["started"])
            for i, r in runs.finished(run_dir).items()}


def _check_files(run_dir: Path, expected: int) -> None:
    done = runs.finished(run_dir)
    assert len(done) == expected
    for run_id in done:
        assert np.isfinite(runs.arrays_of(run_dir, run_id)["theta"]).all()
    assert not list((run_dir / "runs").glob(".*.tmp"))


def test_interrupted_sweep_resumes_without_recomputing(tmp_path):
    path, out = write(tmp_path, SLOW), tmp_path / "out"
    run_dir = out / "slow"
    process = _sweep_process(path, out)
    wait_for_runs(run_dir, 3, process)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == cli.EXIT_INTERRUPTED, err
    assert "resume" in err
    before = _snapshot(run_dir)
    assert 3 <= len(before) < 12
    done = trajopt("run", str(path), "--out", str(out), "--no-figures", "--quiet", "--jobs", "2")
    assert done.returncode == 0, done.stderr
    assert f"{len(before)} finished before" in done.stdout
    after = _snapshot(run_dir)
    assert {k: after[k] for k in before} == before  # finished runs were not recomputed
    _check_files(run_dir, 12)


def _workers(parent: int) -> list[int]:
    """Worker processes of the sweep (spawned children that are not the resource tracker)."""
    children = Path(f"/proc/{parent}/task/{parent}/children").read_text().split()
    workers = []
    for pid in map(int, children):
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ")
        except OSError:
            continue
        if b"spawn_main" in cmdline:
            workers.append(pid)
    return workers


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs /proc")
def test_killed_worker_loses_no_run_and_rerun_completes(tmp_path):
    path, out = write(tmp_path, SLOW), tmp_path / "out"
    run_dir = out / "slow"
    process = _sweep_process(path, out)
    wait_for_runs(run_dir, 2, process)
    before = _snapshot(run_dir)
    workers = _workers(process.pid)
    assert workers
    os.kill(workers[0], signal.SIGKILL)
    _, err = process.communicate(timeout=300)
    assert process.returncode == 0, err
    assert "worker process died" in err
    after = _snapshot(run_dir)
    assert {k: after[k] for k in before} == before
    _check_files(run_dir, 12)
    again = trajopt("run", str(path), "--out", str(out), "--no-figures", "--quiet")
    assert again.returncode == 0 and "12 finished before" in again.stdout, again.stderr
    assert _snapshot(run_dir) == after


# -- end to end, tables and figures ------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    """The tiny config run by the command line, with tables, figures and the animation."""
    tmp = tmp_path_factory.mktemp("tiny")
    path = write(tmp, TINY)
    done = trajopt("run", str(path), "--out", str(tmp / "out"), "--jobs", "2", "--quiet")
    assert done.returncode == 0, done.stderr
    return tmp / "out" / "tiny"


def test_tiny_config_end_to_end_writes_tables_and_every_figure(tiny_run):
    for name in ("runs.csv", "summary.csv", "summary.md", "summary.tex"):
        assert (tiny_run / "tables" / name).stat().st_size > 0
    manifest = json.loads((tiny_run / "manifest.json").read_text())
    for key in ("python", "casadi", "pinocchio", "ipopt", "commit"):
        assert key in manifest["versions"]
    assert manifest["versions"]["ipopt"].startswith("3.")
    figures = tiny_run / "figures"
    drawn = sorted(p.name for p in figures.iterdir())
    assert [d.split("__")[0] for d in drawn] == ["planar_reach", "single_arm_reach"]  # the best
    for run in figures.iterdir():
        expected = [n for n in NAMES if n != "distances" or run.name.startswith("single")]
        for name in expected:
            for suffix in ("png", "pdf"):
                assert (run / f"{name}.{suffix}").stat().st_size > 1000, (run, name)
    gifs = list(figures.glob("*/motion.gif"))
    assert len(gifs) == 1 and gifs[0].read_bytes()[:6] == b"GIF89a"


def test_table_numbers_equal_the_run_files(tiny_run):
    summary = pd.read_csv(tiny_run / "tables" / "summary.csv")
    records = runs.records(tiny_run)
    assert len(records) == 2 * 2 + 1 * 2 + 1 * 2  # 2 scenarios × (PSO 2 + IPOPT 1 + Hybrid 1)
    assert summary["runs"].sum() == len(records)
    for _, row in summary.iterrows():
        mine = [r for r in records if (r["scenario"], r["solver"]) == (row.scenario, row.solver)]
        metrics = [r["metrics"] for r in mine]
        assert row.runs == len(mine)
        assert row.success_rate_pct == pytest.approx(
            100 * np.mean([m["success"] for m in metrics]), abs=1e-12)
        for column, key, factor in (("phi_int_deg2", "phi_int", 1 / DEG**2),
                                    ("phi_max_deg", "phi_max", 1 / DEG),
                                    ("e_p_mm", "e_p", 1e3), ("tf_s", "tf", 1.0),
                                    ("objective_median", "objective", 1 / DEG**2)):
            expected = np.median([m[key] * factor for m in metrics])
            assert row[column] == pytest.approx(expected, rel=1e-12), (row.solver, column)
        assert row.evaluations == np.median([r["result"]["nfev"] for r in mine])


def test_runner_result_is_the_solver_called_directly(tiny_run):
    """The runner passes the config's options and seed: the same solve in this process gives
    the same point, bit for bit, and the same metrics."""
    record = json.loads((tiny_run / "runs" / "planar_reach__PSO__seed1.json").read_text())
    problem = problems.get("planar_reach")
    direct = ConstrainedPSO(max_iterations=15).solve(problem, seed=1)
    np.testing.assert_array_equal(runs.arrays_of(tiny_run, record["id"])["x"], direct.x)
    assert record["metrics"]["phi_int"] == problem.metrics(direct.x)["phi_int"]


def test_table_figures_and_animate_commands_rebuild_from_the_run_files(tiny_run, tmp_path):
    (tiny_run / "tables" / "summary.csv").unlink()
    done = trajopt("table", str(tiny_run))
    assert done.returncode == 0 and "planar_reach" in done.stdout
    assert (tiny_run / "tables" / "summary.csv").exists()
    run_id = "single_arm_reach__PSO__seed0"
    done = trajopt("figures", str(tiny_run), "--run", run_id)
    assert done.returncode == 0, done.stderr
    assert (tiny_run / "figures" / run_id / "snapshots.pdf").exists()
    gif = tmp_path / "m.gif"
    done = trajopt("animate", str(tiny_run), "--run", run_id, "--fps", "5", "--out", str(gif))
    assert done.returncode == 0 and gif.read_bytes()[:3] == b"GIF"
    done = trajopt("animate", str(tiny_run), "--run", "no_such_run")
    assert done.returncode == cli.EXIT_USAGE and "no_such_run" in done.stderr


def test_figures_of_the_best_run_of_each_named_solver(tiny_run):
    """``--solver`` draws, per scenario, the best run among that solver's runs only (successful
    with the lowest objective first), in the formats asked for."""
    done = trajopt("figures", str(tiny_run), "--solver", "PSO", "--solver", "IPOPT",
                   "--format", "pdf")
    assert done.returncode == 0, done.stderr
    for solver in ("PSO", "IPOPT"):
        for scenario in ("planar_reach", "single_arm_reach"):
            mine = [r for r in runs.records(tiny_run)
                    if (r["scenario"], r["solver"]) == (scenario, solver)]
            best = min(mine, key=lambda r: (not r["metrics"]["success"],
                                            0.0 if r["metrics"]["success"]
                                            else r["metrics"]["violation"],
                                            r["metrics"]["objective"]))
            assert best["id"] in done.stdout
            folder = tiny_run / "figures" / best["id"]
            assert (folder / "joint_angles.pdf").stat().st_size > 1000
    folder = tiny_run / "figures" / "planar_reach__PSO__seed0"
    shutil.rmtree(folder, ignore_errors=True)
    done = trajopt("figures", str(tiny_run), "--run", folder.name, "--format", "pdf")
    assert done.returncode == 0, done.stderr
    assert (folder / "joint_angles.pdf").exists() and not list(folder.glob("*.png"))
    done = trajopt("figures", str(tiny_run), "--solver", "NoSuchSolver")
    assert done.returncode == cli.EXIT_USAGE and "NoSuchSolver" in done.stderr


@pytest.mark.parametrize("command", ["list", "run", "table", "figures", "animate"])
def test_every_command_has_help(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main([command, "--help"])
    assert exit_.value.code == 0
    assert "usage: trajopt" in capsys.readouterr().out


def test_list_names_scenarios_solvers_and_experiments(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    for name in (*problems.names(), "ConstrainedPSO", "Hybrid", "paper-quick", "paper", "peers"):
        assert name in out


# -- Dask -------------------------------------------------------------------------------------


def test_dask_cluster_gives_the_metrics_of_the_local_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    text = """
name = "both"
seeds = 2
[scenarios.planar_reach]
[scenarios.single_arm_reach]
[solvers.PSO]
type = "ConstrainedPSO"
max_iterations = 10
"""
    experiment = config.load(write(tmp_path, text))
    local = sweep.sweep(experiment, tmp_path / "local", jobs=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote = sweep.sweep(experiment, tmp_path / "dask", scheduler=cluster.scheduler_address,
                             progress=False)
    assert local.done == remote.done == 4 and not remote.failed
    mine, theirs = runs.finished(local.run_dir), runs.finished(remote.run_dir)
    assert set(mine) == set(theirs)
    for run_id in mine:
        assert mine[run_id]["metrics"] == theirs[run_id]["metrics"]
        np.testing.assert_array_equal(runs.arrays_of(local.run_dir, run_id)["x"],
                                      runs.arrays_of(remote.run_dir, run_id)["x"])
    assert json.loads((remote.run_dir / "manifest.json").read_text())["sessions"][0][
        "scheduler"] == cluster.scheduler_address


def test_every_run_is_replayed_kinematically_by_pinocchio(tiny_run):
    """Each run's plan, followed with zero momentum through Pinocchio's centroidal map
    (solve_ivp), ends where the CasADi rollout says: a per-run check of the model."""
    for record in runs.finished(tiny_run).values():
        replay = record["replay"]
        assert replay["kinematic_ee_pos_m"] <= 1e-5, record["id"]
        assert replay["kinematic_attitude_rad"] <= 1e-6, record["id"]
        assert np.isfinite(replay["dynamic_ee_pos_m"])


def test_animation_frames_are_evenly_spaced_in_time():
    from experiments.figures import even_frames

    p = problems.get("planar_reach", steps=20, compiled=False)
    t = p.rollout(p.default_guess()).t  # (s + 1)N + 1 samples, clustered at the Gauss nodes
    frames = even_frames(t, 41)
    assert len(frames) == 41 and frames[0] == 0 and frames[-1] == len(t) - 1
    gaps = np.diff(t[frames])
    assert gaps.max() <= 1.5 * t[-1] / 40 and gaps.min() >= 0.5 * t[-1] / 40


def test_the_planning_benchmark_measures_the_hessian_it_is_given(tmp_path):
    """bench_planning's rows for single_arm_reach (one repeat, no cold plan): IPOPT's
    iterations are those of a direct solve with the same Hessian (or KKT solver), and the
    table is written."""
    from experiments import bench_planning
    from solvers import Ipopt
    p = problems.get("single_arm_reach")
    for hessian in ("exact", "modified"):
        out = tmp_path / hessian
        (row,) = bench_planning.main(["--task", "single_arm_reach", "--repeats", "1",
                                      "--hessian", hessian, "--out", str(out)])
        assert row["ipopt_success"] == row["hybrid_success"] == 1
        assert row["ipopt_iterations"] == Ipopt(hessian=hessian).solve(p).nit
        assert "cold_plan_s" not in row and row["hessian"] == hessian
        assert row["new_task_plan_success"] == bench_planning.NEW_TASKS
        assert row["new_task_plan_s"] > row["new_task_s"]
        text = (out / "planning.md").read_text()
        assert text.splitlines()[2].startswith(f"| single_arm_reach | {hessian} |")
        assert "`dual_arm_reach.evaluate` (bench_problems' batch of 40)" in text
    (row,) = bench_planning.main(["--task", "single_arm_reach", "--repeats", "1",
                                  "--linear-solver", "mumps"])
    assert row["linear_solver"] == "mumps" and row["ipopt_success"] == row["hybrid_success"] == 1
    assert row["ipopt_iterations"] == Ipopt(linear_solver="mumps").solve(p).nit
