"""Faults and bad input: every case gives a clear error before work, or recovers by itself,
and nothing finished is lost."""

from __future__ import annotations

import ctypes.util
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from experiments import runs, sweep

ROOT = Path(__file__).resolve().parent.parent

# a tiny function compiled through the cache: f(x) = sin(x0) x1 + x0²
KERNEL = textwrap.dedent("""
    import warnings
    import casadi as ca
    from trajopt.codegen import compile_function
    x = ca.SX.sym("x", 2)
    fn = ca.Function("reliability_probe", [x], [ca.sin(x[0]) * x[1] + x[0] ** 2])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = compile_function(fn)
    print(float(out([0.5, 2.0])), out.is_a("External"), "|".join(str(w.message) for w in caught))
""")
EXPECTED = 0.479425538604203 * 2.0 + 0.25


def probe(cache: Path) -> subprocess.CompletedProcess:
    """Compile and call the tiny kernel in a fresh interpreter with its own cache."""
    env = {**os.environ, "TRAJOPT_CACHE": str(cache), "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", KERNEL], capture_output=True, text=True,
                          env=env, timeout=120)


def check(done: subprocess.CompletedProcess, external: bool) -> str:
    assert done.returncode == 0, done.stderr
    value, is_external, warned = (done.stdout.strip().split(" ", 2) + [""])[:3]
    assert float(value) == pytest.approx(EXPECTED, rel=1e-12)
    assert is_external == str(external)
    return warned


def _library(cache: Path) -> Path:
    (lib,) = (cache / "codegen").glob("reliability_probe_*.so")
    return lib


# -- 1. the compiled-kernel cache ---------------------------------------------------------------


@pytest.mark.parametrize("damage", ["truncate", "empty", "foreign"])
def test_damaged_cached_library_is_rebuilt(tmp_path, damage):
    check(probe(tmp_path), external=True)
    lib = _library(tmp_path)
    good = lib.read_bytes()
    if damage == "truncate":
        lib.write_bytes(good[:5000])
    elif damage == "empty":
        lib.write_bytes(b"")
    else:  # another library under this kernel's name
        lib.write_bytes(_libm())
    check(probe(tmp_path), external=True)
    assert _library(tmp_path).stat().st_size == len(good)
    assert not list((tmp_path / "codegen").glob("*.tmp"))


def _libm() -> bytes:
    name = ctypes.util.find_library("m")
    for folder in ("/lib/x86_64-linux-gnu", "/usr/lib/x86_64-linux-gnu", "/lib64", "/usr/lib"):
        path = Path(folder) / (name or "libm.so.6")
        if path.is_file():
            return path.resolve().read_bytes()
    pytest.skip("no libm to stand in for a foreign library")


def test_library_without_record_is_checked_and_adopted(tmp_path):
    check(probe(tmp_path), external=True)
    lib = _library(tmp_path)
    record = lib.with_suffix(".sha256")
    record.unlink()  # as built before records were kept
    check(probe(tmp_path), external=True)
    assert record.read_text().split()[0] == str(lib.stat().st_size)
    record.unlink()
    lib.write_bytes(lib.read_bytes()[:-100])  # cut short and no record
    check(probe(tmp_path), external=True)
    assert record.is_file()


@pytest.mark.parametrize("kind", ["read-only", "not a directory"])
def test_unwritable_cache_falls_back_to_the_virtual_machine(tmp_path, kind):
    if kind == "read-only":
        if os.geteuid() == 0:
            pytest.skip("root writes into read-only directories")
        (tmp_path / "codegen").mkdir()
        (tmp_path / "codegen").chmod(0o555)
        cache = tmp_path
    else:
        cache = tmp_path / "file"
        cache.write_text("")
    try:
        warned = check(probe(cache), external=False)
    finally:
        if kind == "read-only":
            (tmp_path / "codegen").chmod(0o755)
    assert "virtual machine" in warned


def test_interrupted_build_leaves_no_temporary_file(tmp_path):
    (tmp_path / "codegen").mkdir()
    stale = tmp_path / "codegen" / "reliability_probe_0123.999999999.tmp"  # no such process
    stale.write_bytes(b"partial")
    check(probe(tmp_path), external=True)
    assert not stale.exists()


def test_functions_sharing_a_kernel_are_compiled_into_one_library(tmp_path, monkeypatch):
    """The gradient and Hessian of f(x) = sin(x0) x1 + x0², both calling one SX kernel: one
    library, against the closed forms."""
    import casadi as ca

    from trajopt.codegen import compile_functions
    monkeypatch.setenv("TRAJOPT_CACHE", str(tmp_path))
    xs, x = ca.SX.sym("x", 2), ca.MX.sym("x", 2)
    kernel = ca.Function("shared_probe", [xs], [ca.sin(xs[0]) * xs[1] + xs[0] ** 2])
    f = kernel(x)
    gradient = ca.Function("probe_gradient", [x], [ca.gradient(f, x)])
    hessian = ca.Function("probe_hessian", [x], [ca.hessian(f, x)[0]])
    built = compile_functions([gradient, hessian])
    assert all(fn.is_a("External") for fn in built)
    assert len(list((tmp_path / "codegen").glob("*.so"))) == 1
    a, b = 0.5, 2.0
    np.testing.assert_allclose(np.array(built[0]([a, b])).ravel(),
                               [np.cos(a) * b + 2 * a, np.sin(a)], rtol=1e-14)
    np.testing.assert_allclose(np.array(built[1]([a, b])),
                               [[2 - np.sin(a) * b, np.cos(a)], [np.cos(a), 0.0]], rtol=1e-14)


def test_helpers_raised_to_o3_give_the_bits_of_the_plain_build(tmp_path, monkeypatch, rng):
    """Derivative builds put CasADi's runtime helpers at -O3 (optimised_helpers): a Function
    of sparse and dense products, copies and sums, built at DERIVATIVE_FLAGS with and without
    the pragma, gives the same bits at random points."""
    import casadi as ca

    from trajopt import codegen
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("TRAJOPT_CACHE", str(tmp_path))
    a, b = ca.MX.sym("a", ca.Sparsity.banded(40, 3)), ca.MX.sym("b", 40, 7)
    f = ca.Function("helper_probe", [a, b], [ca.mtimes(a, b), ca.mtimes(b.T, ca.mtimes(a, b)),
                                             ca.sum1(ca.fabs(b)) + ca.dot(b, b)])
    gen = ca.CodeGenerator("helper_probe.c", {"with_header": False})
    gen.add(f)
    code = Path(gen.generate(str(tmp_path) + os.sep)).read_text()
    raised = codegen.optimised_helpers(code)
    assert raised.count('#pragma GCC optimize ("O3")') == 1 and "casadi_mtimes(" in raised
    assert codegen.optimised_helpers("int main(void) { return 0; }\n").startswith("int main")
    load = lambda lib: ca.external("helper_probe", str(lib))  # noqa: E731
    plain, _ = codegen.build_library("helper_probe", code, codegen.DERIVATIVE_FLAGS, load)
    fast, _ = codegen.build_library("helper_probe", raised, codegen.DERIVATIVE_FLAGS, load)
    assert plain is not None and fast is not None
    for _ in range(5):
        args = [rng.normal(size=(40, 40)) * np.array(ca.DM(a.sparsity(), 1)),
                rng.normal(size=(40, 7))]
        for x, y in zip(plain(*args), fast(*args), strict=True):
            np.testing.assert_array_equal(np.array(x), np.array(y))


# -- sweeps: faults, locks, damaged files ---------------------------------------------------------


def write(tmp_path: Path, text: str, name: str = "exp.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def trajopt(*args: str, cache: Path | None = None) -> subprocess.CompletedProcess:
    """The command line in a fresh interpreter, as a user runs it (with its own kernel cache
    when ``cache`` is given)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    if cache is not None:
        env["TRAJOPT_CACHE"] = str(cache)
    return subprocess.run([sys.executable, "-m", "experiments.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, env=env, timeout=600)


def planar(seeds: int = 3, iterations: int = 10, name: str = "planar") -> str:
    return (f'name = "{name}"\nseeds = {seeds}\n[scenarios.planar_reach]\n'
            f'[solvers.PSO]\ntype = "ConstrainedPSO"\nmax_iterations = {iterations}\n')


@pytest.fixture(scope="module")
def finished_dir(tmp_path_factory) -> Path:
    """A run directory of three finished planar runs (no figures)."""
    tmp = tmp_path_factory.mktemp("finished")
    done = trajopt("run", str(write(tmp, planar())), "--out", str(tmp / "out"), "--jobs", "1",
                   "--quiet", "--no-figures")
    assert done.returncode == 0, done.stderr
    return tmp / "out" / "planar"


@pytest.fixture
def copy_dir(finished_dir, tmp_path) -> Path:
    """A fresh copy of :func:`finished_dir` (as ``out/planar``) with its config at
    ``exp.toml``."""
    shutil.copytree(finished_dir, tmp_path / "out" / "planar")
    write(tmp_path, planar())
    return tmp_path / "out" / "planar"


def rerun(run_dir: Path, *extra: str) -> subprocess.CompletedProcess:
    tmp = run_dir.parent.parent
    return trajopt("run", str(tmp / "exp.toml"), "--out", str(tmp / "out"), "--jobs", "1",
                   "--quiet", *extra)


def test_sweep_with_a_truncated_scenario_kernel_rebuilds_it_and_completes(tmp_path):
    cache = tmp_path / "cache"
    path = write(tmp_path, planar(seeds=2))
    first = trajopt("run", str(path), "--out", str(tmp_path / "a"), "--jobs", "2", "--quiet",
                    "--no-figures", cache=cache)
    assert first.returncode == 0, first.stderr
    (lib,) = (cache / "codegen").glob("evaluate_planar2_*.so")  # named after the robot
    size = lib.stat().st_size
    lib.write_bytes(lib.read_bytes()[:5000])  # as `head -c 5000` over itself
    again = trajopt("run", str(path), "--out", str(tmp_path / "b"), "--jobs", "2", "--quiet",
                    "--no-figures", cache=cache)
    assert again.returncode == 0, again.stderr
    assert "2 run now, 0 finished before, 0 failed" in again.stdout
    assert lib.stat().st_size == size
    a, b = (runs.finished(tmp_path / d / "planar") for d in ("a", "b"))
    assert {k: r["metrics"] for k, r in a.items()} == {k: r["metrics"] for k, r in b.items()}


RUN = "planar_reach__PSO__seed1"


def test_truncated_arrays_are_redone_and_figures_work_again(copy_dir):
    npz = copy_dir / "runs" / f"{RUN}.npz"
    npz.write_bytes(npz.read_bytes()[:300])
    assert RUN not in runs.finished(copy_dir)
    figures = trajopt("figures", str(copy_dir), "--run", RUN)
    assert figures.returncode == 2 and str(npz) in figures.stderr, figures.stderr
    done = rerun(copy_dir, "--no-figures")
    assert done.returncode == 0, done.stderr
    assert "1 run now, 2 finished before" in done.stdout
    assert runs.arrays_of(copy_dir, RUN)["theta"].shape[1] == 2
    assert trajopt("animate", str(copy_dir), "--run", RUN).returncode == 0


@pytest.mark.parametrize("damage", ["truncated", "another shape", "another id"])
def test_damaged_run_json_is_named_by_table_and_redone_by_run(copy_dir, damage):
    path = copy_dir / "runs" / f"{RUN}.json"
    text = path.read_text()
    path.write_text({"truncated": text[: len(text) // 2], "another shape": "[1, 2, 3]",
                     "another id": text.replace(f'"{RUN}"', '"other"')}[damage])
    _tabulated_without(copy_dir, path)
    done = rerun(copy_dir, "--no-figures")
    assert done.returncode == 0, done.stderr
    assert "1 run now, 2 finished before" in done.stdout
    assert len(runs.finished(copy_dir)) == 3


def _tabulated_without(run_dir: Path, left_out: Path, runs_left: int = 2) -> None:
    """``trajopt table`` makes the table of the other runs and names ``left_out`` (stderr, the
    caption and tables/flagged.txt)."""
    table = trajopt("table", str(run_dir))
    assert table.returncode == 0, table.stderr
    assert f"left out of the table: {left_out}" in table.stderr, table.stderr
    assert "Traceback" not in table.stderr
    assert str(left_out) in (run_dir / "tables" / "flagged.txt").read_text()
    assert "Left out: 1 run file(s)" in (run_dir / "tables" / "summary.md").read_text()
    summary = pd.read_csv(run_dir / "tables" / "summary.csv")
    assert summary["runs"].sum() == runs_left


def test_stray_file_of_another_shape_is_named(copy_dir):
    stray = copy_dir / "runs" / "notes.json"
    stray.write_text('{"comment": "kept here by hand"}')
    _tabulated_without(copy_dir, stray, runs_left=3)


@pytest.mark.parametrize("edit", ["objective", "success"])
def test_a_hand_edited_run_file_is_flagged_by_table_and_redone_by_run(copy_dir, edit):
    path = copy_dir / "runs" / f"{RUN}.json"
    record = json.loads(path.read_text())
    if edit == "objective":
        record["metrics"]["objective"] = 1e-9
    else:
        record["metrics"]["e_p"], record["metrics"]["success"] = 0.5, True
    path.write_text(json.dumps(record, indent=1))
    _tabulated_without(copy_dir, path)
    assert RUN not in runs.finished(copy_dir)
    done = rerun(copy_dir, "--no-figures")
    assert done.returncode == 0 and "1 run now, 2 finished before" in done.stdout, done.stderr
    assert runs.finished(copy_dir)[RUN]["metrics"]["objective"] != 1e-9


def test_a_stray_copy_of_a_run_file_is_not_counted(copy_dir):
    """A copy under another run's name (no such run in the config): the table keeps the
    config's 3 runs and names the copy."""
    source = copy_dir / "runs" / f"{RUN}.json"
    record = json.loads(source.read_text())
    stray = copy_dir / "runs" / "extra__PSO__seed3.json"
    record["id"] = stray.stem
    stray.write_text(json.dumps(runs.seal({k: v for k, v in record.items()
                                           if k not in ("digest", "x_sha256")},
                                          record["x_sha256"]), indent=1))
    _tabulated_without(copy_dir, stray, runs_left=3)


def test_arrays_of_another_run_are_found(copy_dir):
    """The NPZ of another run put in a run's place: its x is not the one the record sealed."""
    other = sorted(p for p in (copy_dir / "runs").glob("*.npz") if p.stem != RUN)[0]
    shutil.copy(other, copy_dir / "runs" / f"{RUN}.npz")
    assert RUN not in runs.finished(copy_dir)
    _tabulated_without(copy_dir, copy_dir / "runs" / f"{RUN}.npz")


def test_damaged_manifest_is_named_before_any_work(copy_dir):
    manifest = copy_dir / "manifest.json"
    manifest.write_text(manifest.read_text()[:40])
    before = {p.name: p.stat().st_mtime_ns for p in (copy_dir / "runs").iterdir()}
    done = rerun(copy_dir, "--no-figures")
    assert done.returncode == 2 and str(manifest) in done.stderr, done.stderr
    assert {p.name: p.stat().st_mtime_ns for p in (copy_dir / "runs").iterdir()} == before


def test_deleted_manifest_adopts_runs_of_the_same_config_only(copy_dir):
    (copy_dir / "manifest.json").unlink()
    (copy_dir / "config.toml").unlink()
    config = copy_dir.parent.parent / "exp.toml"
    config.write_text(planar(iterations=11))  # a changed config: 11 iterations, not 10
    before = {p.name: p.stat().st_mtime_ns for p in (copy_dir / "runs").iterdir()}
    changed = rerun(copy_dir, "--no-figures")
    assert changed.returncode == 2, changed.stderr
    assert "not a run of" in changed.stderr and "planar_reach__PSO__seed0.json" in changed.stderr
    assert {p.name: p.stat().st_mtime_ns for p in (copy_dir / "runs").iterdir()} == before
    config.write_text(planar())  # the config of the runs: they are adopted, nothing is redone
    same = rerun(copy_dir, "--no-figures")
    assert same.returncode == 0, same.stderr
    assert "0 run now, 3 finished before" in same.stdout
    assert (copy_dir / "manifest.json").is_file()


def test_second_sweep_on_a_locked_run_directory_exits_before_any_work(copy_dir):
    inflight = copy_dir / "runs" / ".planar_reach__PSO__seed9.json.4242.tmp"
    with sweep.locked(copy_dir):
        inflight.write_text("being written by the first sweep")
        second = rerun(copy_dir, "--no-figures")
        assert second.returncode == 2, second.stderr
        assert "another `trajopt run`" in second.stderr and str(os.getpid()) in second.stderr
        assert inflight.exists()  # the first sweep's file was not touched
    inflight.unlink()
    assert rerun(copy_dir, "--no-figures").returncode == 0  # the lock is released


@pytest.mark.parametrize(("line", "field"), [
    ('[solvers."P/S O"]\ntype = "ConstrainedPSO"\n', "solvers.P/S O"),
    ('[solvers."a__b"]\ntype = "ConstrainedPSO"\n', "solvers.a__b"),
    ('[solvers.I]\ntype = "Ipopt"\nipopt_options = { not_an_option = 3 }\n', "not_an_option"),
    ('[solvers.I]\ntype = "Ipopt"\nipopt_options = { mu_strategy = "bogus" }\n', "mu_strategy"),
    ('[solvers.P]\ntype = "ConstrainedPSO"\nmutation = "False"\n', "mutation"),
    ('[solvers.P]\ntype = "ConstrainedPSO"\nmax_evaluations = 10\n', "max_evaluations"),
])
def test_bad_labels_and_solver_options_exit_2_before_any_work(tmp_path, line, field):
    path = write(tmp_path, "seeds = 1\n[scenarios.planar_reach]\n" + line)
    done = trajopt("run", str(path), "--out", str(tmp_path / "out"), "--quiet")
    assert done.returncode == 2, done.stderr
    assert field in done.stderr and "exp.toml" in done.stderr
    assert not (tmp_path / "out").exists()


def test_config_name_cannot_leave_the_output_directory(tmp_path):
    (tmp_path / "sub").mkdir()
    path = write(tmp_path, 'name = "../escape"\n' + planar().split("\n", 1)[1])
    done = trajopt("run", str(path), "--out", str(tmp_path / "sub" / "out"), "--quiet")
    assert done.returncode == 2 and "name" in done.stderr, done.stderr
    assert not (tmp_path / "sub" / "escape").exists()


@pytest.mark.parametrize("kind", ["a file", "inside a file"])
def test_unusable_out_is_named_before_any_work(tmp_path, kind):
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    out = blocker if kind == "a file" else blocker / "deeper"
    done = trajopt("run", str(write(tmp_path, planar())), "--out", str(out), "--quiet")
    assert done.returncode == 2, done.stderr
    assert f"--out {out}" in done.stderr and "Traceback" not in done.stderr


def test_atomic_write_leaves_no_temporary_file_when_writing_fails(tmp_path):
    def fail(f):
        f.write(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        runs.atomic_write(tmp_path / "x.json", fail)
    assert list(tmp_path.iterdir()) == []


# -- the sweep killed: SIGTERM and SIGKILL ------------------------------------------------------

SLOW = planar(seeds=16, iterations=300, name="slow")  # about a second per run


def _descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (workers, the resource tracker), from /proc."""
    found, todo = [], [pid]
    while todo:
        parent = todo.pop()
        for task in Path(f"/proc/{parent}/task").glob("*"):
            try:
                children = [int(c) for c in (task / "children").read_text().split()]
            except OSError:
                continue
            found += children
            todo += children
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")


def _snapshot(run_dir: Path) -> dict[str, tuple[int, str]]:
    """Finished runs: file modification time and start time of the run."""
    return {i: ((run_dir / "runs" / f"{i}.json").stat().st_mtime_ns, r["started"])
            for i, r in runs.finished(run_dir).items()}


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_while_a_run_is_written_stops_the_sweep_once_its_files_are_whole(tmp_path, sig):
    """A SIGTERM inside numpy's zip writer left the NPZ half closed, and the sweep then ended
    on the zip's ValueError (exit 2, not 143): the signal is held until the run is stored."""
    stored = False
    with sweep._sigterm_interrupts():
        expected = sweep.Terminated if sig == signal.SIGTERM else KeyboardInterrupt
        with pytest.raises(expected):
            with sweep._signals_held():
                os.kill(os.getpid(), sig)
                time.sleep(0.05)  # the handler has run: nothing is raised inside
                runs.store(tmp_path, {"id": "r0", "state": "done"}, {"x": np.arange(3.0)})
                stored = True
    assert stored
    with np.load(tmp_path / "runs" / "r0.npz") as arrays:
        np.testing.assert_array_equal(arrays["x"], [0.0, 1.0, 2.0])
    assert runs.read_json(tmp_path / "runs" / "r0.json")["id"] == "r0"


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_killed_sweep_leaves_no_worker_and_loses_no_run(tmp_path, sig):
    path, out = write(tmp_path, SLOW), tmp_path / "out"
    run_dir = out / "slow"
    with open(tmp_path / "log", "w") as log:  # not a pipe: a surviving worker would hold it
        process = subprocess.Popen(
            [sys.executable, "-m", "experiments.cli", "run", str(path), "--out", str(out),
             "--jobs", "2", "--no-figures", "--quiet"], cwd=ROOT, stdout=log, stderr=log,
            env={**os.environ, "PYTHONPATH": str(ROOT)})
        end = time.monotonic() + 300
        while len(list((run_dir / "runs").glob("*.json"))) < 2:
            assert process.poll() is None, (tmp_path / "log").read_text()
            assert time.monotonic() < end, "the sweep made no progress"
            time.sleep(0.05)
        workers = _descendants(process.pid)
        before = _snapshot(run_dir)
        process.send_signal(sig)
        status = process.wait(timeout=60)
    assert workers and 2 <= len(before) < 16
    end = time.monotonic() + 15
    while any(_alive(pid) for pid in workers) and time.monotonic() < end:
        time.sleep(0.1)
    assert not [pid for pid in workers if _alive(pid)], "workers outlived the sweep by 15 s"
    if sig == signal.SIGTERM:
        assert status == 143, (tmp_path / "log").read_text()
        session = runs.read_json(run_dir / "manifest.json")["sessions"][-1]
        assert session["interrupted"] is True and session["signal"] == "SIGTERM"
    else:
        assert status == -signal.SIGKILL
    after = _snapshot(run_dir)
    assert {k: after[k] for k in before} == before  # no finished run lost or redone
    again = trajopt("run", str(path), "--out", str(out), "--jobs", "2", "--no-figures",
                    "--quiet")
    assert again.returncode == 0, again.stderr
    assert f"{len(after)} finished before" in again.stdout
    final = _snapshot(run_dir)
    assert len(final) == 16 and {k: final[k] for k in after} == after
    assert not list((run_dir / "runs").glob(".*.tmp"))


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:{port}", "tcp://nowhere", "ucx:/x"])
def test_dead_or_malformed_scheduler_is_named_before_any_work(tmp_path, address):
    with socket.socket() as probe:  # a port that nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    address = address.format(port=port)
    done = trajopt("run", str(write(tmp_path, planar())), "--out", str(tmp_path / "out"),
                   "--scheduler", address, "--quiet")
    assert done.returncode == 2, done.stderr
    assert f"--scheduler {address}" in done.stderr.replace("'", "")
    assert "Traceback" not in done.stderr and not (tmp_path / "out").exists()


def test_a_listener_that_is_not_dask_is_named_before_any_work(tmp_path):
    """A TCP server that accepts and never answers (not a Dask scheduler): the probe names it
    within its timeout, and the sweep starts nothing (it used to wait forever)."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    port = server.getsockname()[1]
    try:
        done = trajopt("run", str(write(tmp_path, planar())), "--out", str(tmp_path / "out"),
                       "--scheduler", f"tcp://127.0.0.1:{port}", "--quiet")
    finally:
        server.close()
    assert done.returncode == 2, done.stderr
    assert "not a Dask scheduler" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()
