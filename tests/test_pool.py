"""The persistent thread pool (trajopt.pool) against one-thread evaluation of the same code."""

from __future__ import annotations

import os
import subprocess
import threading
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from conftest import in_forked_child

from trajopt import pool
from trajopt.batch import BatchedFunction
from trajopt.codegen import compile_function, find_compiler, library_of

pytestmark = pytest.mark.skipif(not pool.available(), reason="the pool cannot be built here")


def kernel() -> ca.Function:
    """x (3) → two outputs of different sizes, with a map inside (work arrays in use)."""
    x = ca.SX.sym("x", 3)
    inner = ca.Function("pool_inner", [x], [ca.sin(x) * x[0] + ca.cos(x[1] * x[2])])
    y = ca.MX.sym("y", 3)
    stacked = inner.map(4)(ca.repmat(y, 1, 4) * ca.repmat(ca.DM([[1, 2, 3, 4]]), 3, 1))
    return compile_function(ca.Function("pool_probe", [y], [ca.sum2(stacked), ca.vec(stacked)]))


@pytest.mark.parametrize("threads", [2, 3])
@pytest.mark.parametrize("m", [2, 3, 41])
def test_pooled_batches_equal_one_thread(threads, m, rng):
    fn = kernel()
    assert library_of(fn) is not None
    X = rng.normal(size=(m, 3))
    pooled = BatchedFunction(fn, threads)
    assert pooled.pooled
    for got, want in zip(pooled(X), BatchedFunction(fn, 1)(X), strict=True):
        np.testing.assert_array_equal(got, want)


def test_a_forked_child_starts_its_own_workers():
    X = np.arange(30.0).reshape(10, 3) / 7
    want = BatchedFunction(kernel(), 2)(X)[1]  # the parent's workers exist now
    got = in_forked_child(lambda: BatchedFunction(kernel(), 2)(X)[1], timeout=60)
    np.testing.assert_array_equal(got, want)


def test_concurrent_callers_get_their_own_results(rng):
    fn = kernel()
    batched = BatchedFunction(fn, 2)
    inputs = [rng.normal(size=(25, 3)) for _ in range(4)]
    want = [BatchedFunction(fn, 1)(X)[0] for X in inputs]
    got: dict[int, list[np.ndarray]] = {}

    def call(i: int) -> None:
        got[i] = [batched(inputs[i])[0] for _ in range(20)]

    callers = [threading.Thread(target=call, args=(i,)) for i in range(4)]
    for t in callers:
        t.start()
    for t in callers:
        t.join(timeout=60)
    for i in range(4):
        for result in got[i]:
            np.testing.assert_array_equal(result, want[i])


def test_a_failing_point_raises():
    x = ca.MX.sym("x")
    check = ca.Function.jit("pool_fails_below_zero", "if (x[0] < 0) return 1; y[0] = x[0];",
                            ["x"], ["y"], [ca.Sparsity.dense(1, 1)], [ca.Sparsity.dense(1, 1)],
                            {"jit": False})
    fn = compile_function(ca.Function("pool_failing", [x], [check(x) * 2]))
    batched = BatchedFunction(fn, 2)
    np.testing.assert_array_equal(batched(np.array([[1.0], [2.0], [3.0]]))[0], [[2], [4], [6]])
    with pytest.raises(RuntimeError, match="failed"):
        batched(np.array([[1.0], [-2.0], [3.0]]))


def test_the_pool_has_no_data_race_under_thread_sanitizer(tmp_path):
    """pool.c with a stress driver (four callers, batches of 1–401 points on 1–4 threads),
    built with ``-Wall -Wextra -Werror -fsanitize=thread``: no race reported, every output
    right."""
    compiler = find_compiler()
    package = Path(pool.__file__).parent
    probe = subprocess.run([compiler, "-fsanitize=thread", "-x", "c", "-", "-o",
                            str(tmp_path / "probe")], input="int main(void){return 0;}",
                           capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"{compiler} cannot build with ThreadSanitizer here")
    driver = Path(__file__).with_name("c") / "pool_stress.c"
    binary = tmp_path / "pool_stress"
    build = subprocess.run([compiler, "-fsanitize=thread", "-O1", "-g", "-pthread", "-Wall",
                            "-Wextra", "-Werror", f"-I{package}", str(package / "pool.c"),
                            str(driver), "-o", str(binary)], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    env = {**os.environ, "TSAN_OPTIONS": "halt_on_error=1 exitcode=66"}
    run = subprocess.run([str(binary)], capture_output=True, text=True, env=env, timeout=300)
    assert "ThreadSanitizer" not in run.stderr, run.stderr[-3000:]
    assert run.returncode == 0 and run.stdout.startswith("0 wrong batches"), run.stdout


@pytest.mark.parametrize("m", [1, 5, 41])
def test_an_input_of_one_row_is_shared_by_every_point(m, rng):
    """A problem's parameters: one row, read in place by the pool, broadcast on the map; the
    bits of the same row repeated m times."""
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    fn = compile_function(ca.Function("pool_shared", [x, p], [ca.sin(x) * p[0] + p[1]]))
    X, P = rng.normal(size=(m, 3)), rng.normal(size=(1, 2))
    want = BatchedFunction(fn, 1)(X, np.repeat(P, m, axis=0))[0]
    for threads in (1, 2):
        np.testing.assert_array_equal(BatchedFunction(fn, threads)(X, P)[0], want)
