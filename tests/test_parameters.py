"""Every number of a task is an input of the compiled code: a new task on a built robot builds no
library, and its numbers — not the first task's — are the ones evaluated."""

from __future__ import annotations

import warnings

import casadi as ca
import numpy as np
import pytest
from test_define import READY, STAR, pair, poses

import problems
from problems.catalog import SCENARIOS
from problems.robots import SPACECRAFT_HALF, load
from problems.statement import BASE_HALF
from solvers import Ipopt, ipopt
from trajopt import codegen


def no_builds(monkeypatch) -> list:
    """The libraries built from now on (:data:`trajopt.codegen.BUILT`, emptied): a test that
    expects none asserts it stays empty."""
    monkeypatch.setattr(codegen, "BUILT", [])
    return codegen.BUILT


def assert_same_code_new_numbers(first: problems.ScenarioProblem,
                                 second: problems.ScenarioProblem, vm: problems.ScenarioProblem,
                                 monkeypatch) -> None:
    """``second`` (same structure, other numbers) builds nothing once ``first`` is built, and
    evaluates and differentiates as ``vm`` (its statement on CasADi's virtual machine) does."""
    first.evaluate(first.default_guess())
    first.jacobian(first.default_guess()[None])
    Ipopt().prepare(first)
    # as a new process would: from the disk cache, not first's nlpsol
    monkeypatch.setattr(ipopt, "SHARED", ipopt.SharedSolvers())
    built = no_builds(monkeypatch)
    x = np.clip(second.default_guess() + 0.02, second.lower, second.upper)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a build that fell back would warn
        F, G = second.evaluate(x)
        dF, _ = second.jacobian(x[None])
        Ipopt().prepare(second)
    assert built == []
    F_vm, G_vm = vm.evaluate(x)
    np.testing.assert_allclose(F, F_vm, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(G, G_vm, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dF, vm.jacobian(x[None])[0], rtol=1e-9, atol=1e-12)
    F_first, _ = first.evaluate(x)
    assert abs(F_first[0] - F[0]) > 1e-6 * abs(F[0])  # the numbers differ, so does F


def test_a_new_dasr7_task_builds_no_library(monkeypatch):
    bundled = problems.get("dual_arm_reach")
    sc = SCENARIOS["dual_arm_reach"]
    start = sc.theta0 + np.radians(np.tile([5.0, -4.0, 3.0, 6.0, -2.0, 4.0, 1.0], 2))
    goal = sc.task.theta_star + np.radians(np.tile([-3.0, 2.0, 4.0, -5.0, 3.0, -2.0, 2.0], 2))
    task = {"name": "new_goal", "base_box": BASE_HALF, "position_tol": 3e-3, "d_safe": 0.04}
    new = problems.define(load("dasr7"), start, goal, **task)
    vm = problems.define(load("dasr7"), start, goal, **task, compiled=False)
    shape = bundled.transcription.parameters.values.shape
    assert new.transcription.parameters.values.shape == shape
    assert_same_code_new_numbers(bundled, new, vm, monkeypatch)


@pytest.mark.slow
def test_a_new_panda_pair_task_builds_no_library(monkeypatch):
    start = np.concatenate([READY, READY])
    geometry = {"capsule_radius": 0.06, "base_box": SPACECRAFT_HALF}
    first = problems.define(pair(), start, poses(STAR), **geometry)
    moved = np.clip(start + 0.05, pair().lower, pair().upper), poses(STAR + 0.1)
    assert_same_code_new_numbers(first, problems.define(pair(), *moved, **geometry),
                                 problems.define(pair(), *moved, **geometry, compiled=False),
                                 monkeypatch)


@pytest.mark.parametrize("name", ["dual_arm_reach", "dual_arm_capture"])
def test_the_planning_benchmark_states_new_numbers_of_the_same_structure(name):
    from experiments.bench_planning import new_task

    p = problems.get(name, compiled=False)
    q = problems.ScenarioProblem(new_task(p), compiled=False)
    assert [(k, np.size(v)) for k, v in q.transcription.parameters.numbers.items()] == \
        [(k, np.size(v)) for k, v in p.transcription.parameters.numbers.items()]
    mine, theirs = p.transcription.parameters.numbers, q.transcription.parameters.numbers
    moved = [k for k in mine if not np.array_equal(mine[k], theirs[k])]
    assert {"theta0", "sample_offsets"} <= set(moved)
    assert {"goal_pos", "goal_rot"} <= set(moved) or "target_precession" in moved


def test_the_nlp_structure_names_the_graph_not_the_numbers():
    from experiments.bench_planning import new_task

    p = problems.get("single_arm_reach", compiled=False)
    q = problems.ScenarioProblem(new_task(p), compiled=False)
    structure = p.nlp().structure
    assert len(structure) == 64 and q.nlp().structure == structure
    sc = p.scenario
    for changed in ({"steps": 19}, {"check_times": 20}):  # the graph's size
        assert problems.ScenarioProblem(sc, compiled=False, **changed).nlp().structure \
            != structure
    import dataclasses  # a constant of the kernels (and so of f and g): the capsules' radius

    thicker = dataclasses.replace(sc, capsule_radius=sc.capsule_radius + 0.01)
    assert problems.ScenarioProblem(thicker, compiled=False).nlp().structure != structure


def test_the_nlp_structure_names_the_derivatives_it_is_built_from(monkeypatch):
    """Other derivatives of the clearance kernel (which f and g do not contain) are another
    structure: the digest covers what the derivatives are built from."""
    from problems.transcription import CapsuleClearances

    p = problems.get("dual_arm_reach", compiled=False)
    nlp = p.nlp()
    own = CapsuleClearances.derivatives

    def scaled(self: CapsuleClearances) -> tuple:
        jac, hess, n = own(self)
        t, a = (ca.MX.sym(hess.name_in(i), hess.sparsity_in(i)) for i in range(2))
        return jac, ca.Function(hess.name(), [t, a], [2 * hess(t, a)]), n

    monkeypatch.setattr(CapsuleClearances, "derivatives", scaled)
    other = problems.ScenarioProblem(p.scenario, compiled=False).nlp()
    f = ca.Function("f", [other.z, other.p], [other.f, other.g]).serialize()
    assert f == ca.Function("f", [nlp.z, nlp.p], [nlp.f, nlp.g]).serialize()
    assert other.structure != nlp.structure


def test_a_new_task_solves_on_the_shared_nlp_solver_as_on_its_own(monkeypatch):
    from experiments.bench_planning import new_task

    p = problems.get("single_arm_reach")
    q = problems.ScenarioProblem(new_task(p))
    first = Ipopt().solve(p)
    solver = Ipopt().nlpsol(p)[1]
    shared = Ipopt().solve(q)
    assert Ipopt().nlpsol(q)[1] is solver
    again = Ipopt().solve(p)  # q's numbers are not left behind in the shared solver
    assert again.x.tobytes() == first.x.tobytes() and again.nit == first.nit
    monkeypatch.setattr(ipopt, "SHARED", ipopt.SharedSolvers())
    alone = Ipopt().solve(q)
    assert Ipopt().nlpsol(q)[1] is not solver
    assert alone.x.tobytes() == shared.x.tobytes() and alone.nit == shared.nit
    assert shared.success and np.abs(shared.x - first.x).max() > 1e-3


def test_another_hessian_builds_its_nlpsol_on_the_compiled_functions_of_the_structure(
        monkeypatch):
    """The exact Hessian's solver beside the modified one's (the Hybrid's stage beside
    ``Ipopt()``): the derivatives are compiled (or loaded) once, and the second solver solves
    as it does with functions of its own."""
    p = problems.get("single_arm_reach")
    monkeypatch.setattr(ipopt, "SHARED", ipopt.SharedSolvers())
    monkeypatch.setattr(ipopt, "COMPILED", ipopt.SharedSolvers())
    calls, compiled = [], ipopt._compiled
    monkeypatch.setattr(ipopt, "_compiled", lambda *a: calls.append(a) or compiled(*a))
    Ipopt(hessian="exact").prepare(p)
    shared = Ipopt(hessian="modified").solve(p)
    assert len(calls) == 1
    monkeypatch.setattr(ipopt, "SHARED", ipopt.SharedSolvers())
    monkeypatch.setattr(ipopt, "COMPILED", ipopt.SharedSolvers())
    alone = Ipopt(hessian="modified").solve(p)
    assert len(calls) == 2
    assert alone.x.tobytes() == shared.x.tobytes() and alone.nit == shared.nit
    assert shared.success


def test_a_solver_whose_build_fell_back_to_the_vm_is_not_shared(monkeypatch):
    p = problems.get("single_arm_reach")
    monkeypatch.setattr(ipopt, "SHARED", ipopt.SharedSolvers())
    monkeypatch.setattr(ipopt, "COMPILED", ipopt.SharedSolvers())
    compiled = ipopt._compiled
    monkeypatch.setattr(ipopt, "_compiled", lambda *a: (compiled(*a)[0], False))
    failed = Ipopt().nlpsol(p)[1]
    assert Ipopt().nlpsol(p)[1] is not failed  # tried again
    monkeypatch.setattr(ipopt, "_compiled", compiled)
    built = Ipopt().nlpsol(p)[1]
    assert Ipopt().nlpsol(p)[1] is built
