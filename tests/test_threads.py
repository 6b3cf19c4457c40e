"""Every compiled path called from many threads at once gives the bits of one caller.

Eight threads call one problem's ``evaluate`` thousands of times each (single points and
batches; compiled with the pool, compiled on one thread, and on CasADi's virtual machine), then
one solver object from several threads; every result is compared bit for bit with the same call
made alone. ``.ci/run`` runs this module ten times in a row.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np
import pytest
from conftest import in_forked_child

import problems
from solvers import ConstrainedPSO, Ipopt

THREADS = 8


def hammer(call: Callable[[int], object], n_threads: int = THREADS,
           calls: int = 1) -> list[list[object]]:
    """``call(i)`` ``calls`` times on each of ``n_threads`` threads started together; the
    results per thread, in order (an exception in a thread is raised here)."""
    results: list[list[object]] = [[] for _ in range(n_threads)]
    errors: list[BaseException] = []
    start = threading.Barrier(n_threads)

    def run(t: int) -> None:
        try:
            start.wait()
            for i in range(calls):
                results[t].append(call(t * calls + i))
        except BaseException as error:  # noqa: BLE001 (re-raised in the caller)
            errors.append(error)

    workers = [threading.Thread(target=run, args=(t,)) for t in range(n_threads)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    if errors:
        raise errors[0]
    return results


@pytest.mark.parametrize("options", [{}, {"threads": 1}, {"threads": 2},
                                     {"compiled": False}],
                         ids=["default", "threads=1", "pool", "vm"])
@pytest.mark.parametrize("batch", [1, 40])
def test_evaluate_from_eight_threads_gives_the_bits_of_one(options, batch):
    p = problems.get("planar_reach", **options)
    rng = np.random.default_rng(7)
    points = rng.uniform(p.lower, p.upper, size=(64, batch, p.n_var))
    alone = [p.evaluate(X) for X in points]
    calls = (3000 if batch == 1 else 300) // (10 if options.get("compiled") is False else 1)
    got = hammer(lambda i: (i % 64, p.evaluate(points[i % 64])), calls=calls)
    for per_thread in got:
        for k, (F, G) in per_thread:
            np.testing.assert_array_equal(F, alone[k][0])
            np.testing.assert_array_equal(G, alone[k][1])


def test_jacobian_and_metrics_from_eight_threads_give_the_bits_of_one():
    p = problems.get("planar_reach", threads=1)
    rng = np.random.default_rng(8)
    points = rng.uniform(p.lower, p.upper, size=(16, p.n_var))
    alone = [(p.jacobian(x[None]), p.metrics(x, torques=False)) for x in points]
    got = hammer(lambda i: (i % 16, p.jacobian(points[i % 16][None]),
                            p.metrics(points[i % 16], torques=False)), calls=40)
    for per_thread in got:
        for k, (dF, dG), metrics in per_thread:
            np.testing.assert_array_equal(dF, alone[k][0][0])
            np.testing.assert_array_equal(dG, alone[k][0][1])
            np.testing.assert_equal(metrics, alone[k][1])  # NaN d_min equals NaN


def test_one_swarm_object_on_four_threads_gives_the_serial_results():
    p = problems.get("planar_reach", threads=1)
    pso = ConstrainedPSO(swarm_size=20, max_iterations=30)
    alone = [pso.solve(p, seed=s) for s in range(4)]
    got = hammer(lambda s: pso.solve(p, seed=s), n_threads=4)
    for s, (r,) in enumerate(got):
        np.testing.assert_array_equal(r.x, alone[s].x)
        assert (r.f, r.nfev, r.success) == (alone[s].f, alone[s].nfev, alone[s].success)


def test_one_ipopt_object_on_four_threads_gives_the_serial_results():
    p = problems.get("planar_reach")
    ipopt = Ipopt(compiled=False)
    starts = [np.clip(p.default_guess() + 0.05 * k, p.lower, p.upper) for k in range(4)]
    alone = [ipopt.solve(p, x0=x) for x in starts]
    got = hammer(lambda k: ipopt.solve(p, x0=starts[k]), n_threads=4)
    for k, (r,) in enumerate(got):
        np.testing.assert_array_equal(r.x, alone[k].x)
        assert (r.status, r.nit, r.nfev) == (alone[k].status, alone[k].nit, alone[k].nfev)


def test_a_forked_child_computes_the_parallel_hessian_on_a_worker_of_its_own():
    """Forked while the parent's Hessian worker is taken (its lock held, as by a thread in
    the middle of a Hessian), a child starts a worker of its own and gives the parent's bits."""
    from solvers import parallel_derivatives
    p = problems.get("single_arm_reach")
    nlp, rng = p.nlp(), np.random.default_rng(10)
    hess = Ipopt(hessian="exact").nlpsol(p)[1].get_function("nlp_hess_l")
    assert parallel_derivatives.behind(hess) is not None
    args = [nlp.lbz + 0.4 * (nlp.ubz - nlp.lbz), nlp.p_value, 1.0,
            rng.normal(size=nlp.g.numel())]
    with parallel_derivatives.threads(2):
        want = np.array(hess(*args))  # the parent's worker runs now
    with parallel_derivatives.WORKER._turn:
        got = in_forked_child(lambda: np.array(hess(*args)))
    np.testing.assert_array_equal(got, want)


def test_ipopt_prepares_its_libraries_side_by_side_under_casadis_lock(monkeypatch):
    """A sweep prepares IPOPT while it holds CasADi's lock (experiments.runs.prepare): the
    derivative libraries that build side by side must not wait for it in another thread."""
    from solvers import ipopt
    from trajopt.codegen import CASADI_LOCK
    monkeypatch.setattr(ipopt, "SHARED", ipopt.SharedSolvers())  # none of earlier tests'
    p = problems.get("single_arm_reach")
    errors: list[BaseException] = []

    def prepare() -> None:
        try:
            with CASADI_LOCK:
                Ipopt().prepare(p)
        except BaseException as error:  # noqa: BLE001 (reported below)
            errors.append(error)

    worker = threading.Thread(target=prepare, daemon=True)
    worker.start()
    worker.join(300)
    assert not worker.is_alive(), "Ipopt.prepare under CASADI_LOCK did not finish"
    assert not errors, errors
    assert Ipopt().solve(p).success



def test_threads_that_build_one_solver_at_once_all_get_the_first_kept_and_the_last_used_stay():
    from solvers.ipopt import SharedSolvers

    shared, built = SharedSolvers(size=2), []
    meet = threading.Barrier(THREADS)

    def need(_: int) -> object:
        solver = shared.find(("a",))
        if solver is None:
            mine = object()
            built.append(mine)
            meet.wait()  # every thread has missed it and built one
            solver = shared.keep(("a",), mine)
        return solver

    got = [r[0] for r in hammer(need)]
    assert len(built) == THREADS and got[0] in built and all(r is got[0] for r in got)
    b, c = object(), object()
    shared.keep(("b",), b)
    assert shared.find(("a",)) is got[0]  # a is now the last used
    shared.keep(("c",), c)  # so b goes
    assert shared.find(("b",)) is None
    assert shared.find(("a",)) is got[0] and shared.find(("c",)) is c
