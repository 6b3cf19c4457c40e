"""Peer optimisers behind our interface: budgets kept, honest reports, and CMA-ES solving a CEC
2006 problem (a check that the wrapper passes the constraints the right way round)."""

from __future__ import annotations

import numpy as np
import pytest

from problems.benchmarks import CEC2006
from solvers import CMAES, DifferentialEvolution, PygmoGACO, PymooPSO, PyswarmsPSO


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
