"""Peer optimisers behind our interface: budgets kept, honest reports, CMA-ES solving a CEC
2006 problem (a check that the wrapper passes the constraints the right way round), and every
solver's ``solve(problem, *, x0, seed)``."""

from __future__ import annotations

import numpy as np
import pytest

import problems
import solvers
from problems.benchmarks import CEC2006
from solvers import CMAES, DifferentialEvolution, PygmoGACO, PymooPSO, PyswarmsPSO
from solvers.base import Solver


@pytest.mark.parametrize("kind", [CMAES, PygmoGACO, DifferentialEvolution, PymooPSO,
                                  PyswarmsPSO])
def test_peer_keeps_the_budget_and_reports_raw_violation(kind):
    bench = CEC2006["g06"]
    p = bench.problem()
    r = kind(max_evaluations=3_000).solve(p, seed=1)
    assert r.nfev <= 3_000
    assert np.all(r.x >= p.lower) and np.all(r.x <= p.upper)
    _, G = p.evaluate(r.x)
    assert r.violation == pytest.approx(np.maximum(G, 0).sum())
    assert r.maxcv == pytest.approx(max(0.0, G.max()))
    assert r.feasible == (r.violation <= 1e-6)


def test_cma_es_solves_g06_and_g11():
    for name in ("g06", "g11"):
        bench = CEC2006[name]
        r = CMAES(max_evaluations=20_000).solve(bench.problem(), seed=0)
        assert bench.solved(r.x), (name, bench.error(r.x))
        assert 18_000 < r.nfev <= 20_000  # the restarts use the budget


def _recording_problem(seen: list):
    """A 3-variable sphere with one constraint whose evaluations are recorded batch by batch."""
    def objective(X):
        seen.append(np.array(X, copy=True))
        return ((X - 0.3) ** 2).sum(axis=1)

    return problems.from_functions(objective, lambda X: 0.2 - X[:, :1], np.zeros(3), np.ones(3))


@pytest.mark.parametrize("kind", sorted(solvers.TYPES))
def test_every_solver_takes_x0_and_seed_as_keywords(kind):
    """The one contract (solvers.base.Solver): x0's rows start the search, the seed fixes it."""
    if kind == "Ipopt":  # needs an NLP view: its x0 is tested on the scenarios (test_ipopt)
        pytest.skip("Ipopt's x0 is tested with an NLP problem")
    options = {"Hybrid": {"pso": {"max_evaluations": 200}, "ipopt": {"compiled": False}},
               "ConstrainedPSO": {"max_evaluations": 200}}.get(kind, {"max_evaluations": 200})
    solver = solvers.make(kind, **options)
    assert isinstance(solver, Solver)
    x0 = np.array([[0.9, 0.1, 0.8], [0.7, 0.6, 0.2]])
    if kind == "Hybrid":  # no NLP view either: its swarm stage takes x0
        solver = solver.pso
    seen: list = []
    first = solver.solve(_recording_problem(seen), x0=x0, seed=3)
    evaluated = np.vstack(seen)
    if kind == "cma_es":  # x0's first row is the first mean of the search
        assert np.linalg.norm(seen[0].mean(axis=0) - x0[0]) < np.linalg.norm(
            seen[0].mean(axis=0) - 0.5)
    else:
        for row in x0:
            assert np.any(np.all(np.abs(evaluated - row) < 1e-12, axis=1)), (kind, row)
    seen.clear()
    again = solver.solve(_recording_problem(seen), x0=x0, seed=3)
    np.testing.assert_array_equal(first.x, again.x)
    with pytest.raises(ValueError, match="x0"):
        solver.solve(_recording_problem([]), x0=np.full(3, 2.0), seed=3)
