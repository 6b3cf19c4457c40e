"""IPOPT on the scenarios' NLP view: exact derivatives, and the PSO → IPOPT hybrid."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import problems
from solvers import ConstrainedPSO, Hybrid, Ipopt, parallel_derivatives

OPTIMUM = Path(__file__).resolve().parents[1] / "results" / "planar_reach_optimum.json"


def test_nlp_derivatives_match_finite_differences():
    p = problems.get("dual_arm_reach")
    nlp = p.nlp()
    grad = ca.Function("nlp_derivatives", [nlp.z, nlp.p],
                       [nlp.f, nlp.g, ca.gradient(nlp.f, nlp.z), ca.jacobian(nlp.g, nlp.z)])
    rng = np.random.default_rng(5)
    x = np.clip(p.default_guess() + rng.normal(size=p.n_var) * 0.05, p.lower, p.upper)
    z = nlp.to_z(x, p.execution_time(x) * 1.2)
    _, _, g_f, j_g = (np.array(a) for a in grad(z, nlp.p_value))
    h = 1e-6
    for i in rng.choice(z.size, size=10, replace=False):
        step = np.zeros(z.size)
        step[i] = h
        plus, minus = grad(z + step, nlp.p_value), grad(z - step, nlp.p_value)
        fd_f = (float(plus[0]) - float(minus[0])) / (2 * h)
        fd_g = (np.array(plus[1]) - np.array(minus[1])).ravel() / (2 * h)
        assert g_f[i, 0] == pytest.approx(fd_f, rel=1e-5, abs=1e-9)
        np.testing.assert_allclose(j_g[:, i], fd_g, rtol=1e-5, atol=1e-5 * max(1.0, np.abs(
            j_g[:, i]).max()))




HESSIAN_APPROXIMATION = 3e-4
"""Column-wise relative error of the Hessian of the approximate rollout against that of f and g
(≤ 6e-5 on dual_arm_reach at its guess and optimum), central differences' error included."""


def _random_point(nlp, rng: np.random.Generator) -> np.ndarray:
    return nlp.lbz + rng.uniform(0.2, 0.8, size=nlp.lbz.size) * (nlp.ubz - nlp.lbz)


@pytest.mark.parametrize("name", ["single_arm_reach", "dual_arm_capture",
                                  pytest.param("dual_arm_reactionless", marks=pytest.mark.slow),
                                  pytest.param("dual_arm_capture_tumbling",
                                               marks=pytest.mark.slow)])
def test_chain_rule_derivatives_equal_casadis_own(name):
    """The scenario's derivatives by the chain rule through its kernels (problems.derivatives)
    against CasADi's differentiation as one graph, on the VM, at random points and
    multipliers: of f and g for the gradient and Jacobian, of the Hessian's own terms (the
    approximate rollout's) for the Hessian; the same numbers summed in another order."""
    p = problems.get(name)
    nlp, rng = p.nlp(), np.random.default_rng(11)
    oracle = ca.Function("nlp", [nlp.z, nlp.p], [nlp.f, nlp.g], ["x", "p"], ["f", "g"])
    settings = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}}
    solver = ca.nlpsol("reference", "ipopt", oracle, settings)
    curvature = ca.nlpsol("curvature", "ipopt", nlp.hessian_parts.model, settings)
    for _ in range(2):
        z, lam = _random_point(nlp, rng), rng.normal(size=nlp.g.numel())
        for option, reference in (("grad_f", "nlp_grad_f"), ("jac_g", "nlp_jac_g"),
                                  ("hess_lag", "nlp_hess_l")):
            args = [z, nlp.p_value] + ([0.7, lam] if option == "hess_lag" else [])
            own = nlp.derivatives[option].call(args)
            ref = (curvature if option == "hess_lag" else solver).get_function(
                reference).call(args)
            for a, b in zip(own, ref, strict=True):
                a, b = np.array(ca.densify(a)), np.array(ca.densify(b))
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * max(1.0, np.abs(b).max()))


def test_chain_rule_hessian_matches_differences_of_the_gradient():
    """∇²L of the chain rule against central differences of λ_f ∇f + ∂gᵀλ_g from the
    gradient and Jacobian of the Hessian's own terms (dual_arm_reach: ω_b and the clearances
    lifted); and against those of f and g, which it approximates, at the default guess."""
    p = problems.get("dual_arm_reach")
    nlp, rng = p.nlp(), np.random.default_rng(2)
    d = nlp.derivatives
    model = ca.Function("model", [nlp.z, nlp.p], nlp.hessian_parts.model(nlp.z, nlp.p))
    first = ca.Function("first", [nlp.z, nlp.p], [ca.gradient(model(nlp.z, nlp.p)[0], nlp.z),
                                                  ca.jacobian(model(nlp.z, nlp.p)[1], nlp.z)])
    guess = nlp.to_z(p.default_guess(), p.execution_time(p.default_guess()))
    for z, exact in ((_random_point(nlp, rng), False), (guess, True)):
        lam, lam_f = rng.normal(size=nlp.g.numel()), 0.7

        def grad_l(at: np.ndarray, exact: bool = exact, lam: np.ndarray = lam,
                   lam_f: float = lam_f) -> np.ndarray:
            if exact:  # f and g's own
                g_f = np.array(d["grad_f"](at, nlp.p_value)[1]).ravel()
                jac = np.array(ca.densify(d["jac_g"](at, nlp.p_value)[1]))
            else:
                g_f, jac = (np.array(ca.densify(a)) for a in first(at, nlp.p_value))
                g_f = g_f.ravel()
            return lam_f * g_f + jac.T @ lam

        hess = np.array(ca.densify(d["hess_lag"](z, nlp.p_value, lam_f, lam)))
        hess = np.triu(hess) + np.triu(hess, 1).T
        h = 1e-6
        for i in rng.choice(z.size, size=8, replace=False):
            step = np.zeros(z.size)
            step[i] = h
            column = (grad_l(z + step) - grad_l(z - step)) / (2 * h)
            tol = HESSIAN_APPROXIMATION if exact else 1e-5
            np.testing.assert_allclose(hess[:, i], column, rtol=tol,
                                       atol=tol * np.abs(hess[:, i]).max())


def _called(fn: ca.Function) -> list[ca.Function]:
    """The Functions that an MX Function calls."""
    return [fn.instruction_MX(k).which_function() for k in range(fn.n_instructions())
            if fn.instruction_id(k) == ca.OP_CALL]


def test_compiled_derivatives_match_the_virtual_machine():
    """f and g, and the gradient, constraint Jacobian and Lagrangian Hessian that IPOPT calls,
    compiled (the gradient and Jacobian read from the iterate's, the Hessian as the sum of its
    compiled parts), against the same Functions on CasADi's VM."""
    p = problems.get("single_arm_reach")
    compiled = Ipopt(hessian="exact").nlpsol(p)[1]
    vm = Ipopt(hessian="exact", compiled=False).nlpsol(p)[1]
    assert compiled.oracle().is_a("External") and not vm.oracle().is_a("External")
    nlp, rng = p.nlp(), np.random.default_rng(3)
    x = rng.uniform(p.lower, p.upper)
    z = np.clip(nlp.to_z(x, p.execution_time(x)), nlp.lbz, nlp.ubz)
    for a, b in zip(compiled.oracle()(z, nlp.p_value), vm.oracle()(z, nlp.p_value),
                    strict=True):
        np.testing.assert_allclose(np.array(a), np.array(b), rtol=1e-12, atol=1e-14)
    for name in ("nlp_grad_f", "nlp_jac_g", "nlp_hess_l"):
        fast, slow = compiled.get_function(name), vm.get_function(name)
        parallel = parallel_derivatives.behind(fast)
        if name == "nlp_hess_l":
            parts = _called(fast if parallel is None else parallel.sequential)
            assert len(parts) == 2 + len(nlp.hessian_parts.curvatures) == 4
            assert all(f.is_a("External") for f in parts)
        else:
            assert (fast if parallel is None else parallel.compiled).is_a("External")
        assert not slow.is_a("External")
        given = {"x": z, "p": nlp.p_value}
        args = [given.get(fast.name_in(i), rng.normal(size=fast.sparsity_in(i).shape))
                for i in range(fast.n_in())]
        for a, b in zip(fast.call(args), slow.call(args), strict=True):
            a, b = np.array(a), np.array(b)
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12 * max(1.0, np.abs(b).max()))


def test_the_hessian_built_in_parts_gives_the_bits_of_one_library():
    """IPOPT's Hessian as the sum of four libraries that build side by side, against the
    same Hessian compiled as one Function: equal bit for bit (the parts are the same
    operations, only in other files), so splitting it moves no iterate."""
    from trajopt.codegen import HESSIAN_FLAGS, compile_function
    p = problems.get("single_arm_reach")
    nlp, rng = p.nlp(), np.random.default_rng(4)
    parts = Ipopt(hessian="exact").nlpsol(p)[1].get_function("nlp_hess_l")
    whole = compile_function(nlp.hessian_parts.assembled(), HESSIAN_FLAGS)
    assert whole.is_a("External")
    for _ in range(3):
        z = _random_point(nlp, rng)
        args = [z, nlp.p_value, rng.uniform(0.5, 2), rng.normal(size=nlp.g.numel())]
        np.testing.assert_array_equal(np.array(parts(*args)), np.array(whole(*args)))


def test_the_parallel_hessian_gives_the_bits_of_its_parts_summed_on_one_thread(monkeypatch):
    """IPOPT's Hessian runs its curvatures on the worker thread, beside Tᵀ∇²L̃T: the same bits
    as the parts' sum on one thread (a zero's sign aside), at random points and multipliers,
    also when four threads call it at once; within ``threads(1)`` (a problem's ``threads=1``)
    the caller computes both, to the same bits."""
    from tests.test_threads import hammer
    p = problems.get("dual_arm_reach")
    nlp, rng = p.nlp(), np.random.default_rng(9)
    hess = Ipopt(hessian="exact").nlpsol(p)[1].get_function("nlp_hess_l")
    parallel = parallel_derivatives.behind(hess)
    assert parallel is not None, "the parts are compiled"
    ran_on: set[str] = set()

    def spied(call):
        def run(inputs):
            ran_on.add(threading.current_thread().name)
            return call(inputs)
        return run

    monkeypatch.setattr(parallel, "_curvatures", [spied(c) for c in parallel._curvatures])
    points = [[_random_point(nlp, rng), nlp.p_value, rng.uniform(0.5, 2),
               rng.normal(size=nlp.g.numel())] for _ in range(4)]
    alone = [np.array(parallel.sequential(*args)) for args in points]
    with parallel_derivatives.threads(2):
        for args, want in zip(points, alone, strict=True):
            assert np.count_nonzero(want) > 0.5 * want.size
            np.testing.assert_array_equal(np.array(hess(*args)), want)
        got = hammer(lambda i: (i % 4, np.array(hess(*points[i % 4]))), n_threads=4, calls=5)
    for k, h in (r for per_thread in got for r in per_thread):
        np.testing.assert_array_equal(h, alone[k])
    assert ran_on == {"trajopt-derivatives"}
    ran_on.clear()
    with parallel_derivatives.threads(1):
        np.testing.assert_array_equal(np.array(hess(*points[0])), alone[0])
    assert ran_on == {threading.current_thread().name}
    ran_on.clear()
    one = problems.get("dual_arm_reach", threads=1)  # its NLP shares the compiled Hessian
    np.testing.assert_array_equal(Ipopt(hessian="exact").solve(one).x,
                                  Ipopt(hessian="exact").solve(p).x)
    assert ran_on == {threading.current_thread().name, "trajopt-derivatives"}


class _Spy:
    """A compiled call that notes the threads it ran on."""

    def __init__(self, call) -> None:
        self.call, self.ran_on = call, []

    def __call__(self, inputs):
        self.ran_on.append(threading.current_thread().name)
        return self.call(inputs)

    @property
    def outputs(self):
        return self.call.outputs


def test_the_iterate_gives_the_bits_of_the_compiled_gradient_and_jacobian(monkeypatch):
    """IPOPT's gradient and Jacobian read from the iterate (∂g/∂x computed on the worker
    during the ∇f call, read by the ∂g/∂x call at the same point): the bits of the compiled
    Functions called by CasADi, at the last ∇f call's point and at others (another x, another
    p), also when four threads call them at once, and within ``threads(1)``; the Hessian at
    that point (with the iterate's lifted values) and at another, the bits of its parts summed
    on one thread."""
    from tests.test_threads import hammer
    p = problems.get("dual_arm_reach")
    nlp, rng = p.nlp(), np.random.default_rng(11)
    solver = Ipopt(hessian="exact").nlpsol(p)[1]
    grad, jac, hess = (solver.get_function(name)
                       for name in ("nlp_grad_f", "nlp_jac_g", "nlp_hess_l"))
    of_grad, of_jac, of_hess = (parallel_derivatives.behind(f) for f in (grad, jac, hess))
    iterate = of_grad.iterate
    assert of_jac.iterate is iterate and of_hess.iterate is iterate
    spy, own_lifted = _Spy(iterate._jac), _Spy(of_hess._lifted)
    monkeypatch.setattr(iterate, "_jac", spy)
    monkeypatch.setattr(of_hess, "_lifted", own_lifted)

    def want(fn, *args):
        return [np.array(out) for out in fn(*args)]

    def same(got, expected):
        for a, b in zip(got, expected, strict=True):
            np.testing.assert_array_equal(np.array(a), b)

    z1, z2 = _random_point(nlp, rng), _random_point(nlp, rng)
    p1 = nlp.p_value
    p2 = p1 + rng.normal(scale=1e-3, size=p1.shape)
    lam = [rng.uniform(0.5, 2), rng.normal(size=nlp.g.numel())]
    with parallel_derivatives.threads(2):
        same(grad(z1, p1), want(of_grad.compiled, z1, p1))
        same(jac(z1, p1), want(of_jac.compiled, z1, p1))
        assert spy.ran_on == ["trajopt-derivatives"]  # during the ∇f call, read after
        same(jac(z2, p1), want(of_jac.compiled, z2, p1))
        grad(z1, p1)
        same(jac(z1, p2), want(of_jac.compiled, z1, p2))
        assert spy.ran_on == ["trajopt-derivatives", threading.current_thread().name] * 2
        grad(z1, p1)
        np.testing.assert_array_equal(np.array(hess(z1, p1, *lam)),
                                      np.array(of_hess.sequential(z1, p1, *lam)))
        assert own_lifted.ran_on == []
        np.testing.assert_array_equal(np.array(hess(z2, p1, *lam)),
                                      np.array(of_hess.sequential(z2, p1, *lam)))
        assert len(own_lifted.ran_on) == 1
        points = [_random_point(nlp, rng) for _ in range(4)]
        wanted = [(want(of_grad.compiled, z, p1), want(of_jac.compiled, z, p1))
                  for z in points]
        got = hammer(lambda i: (i % 4, grad(points[i % 4], p1), jac(points[i % 4], p1)),
                     n_threads=4, calls=5)
    for k, g, j in (r for per_thread in got for r in per_thread):
        same(g, wanted[k][0])
        same(j, wanted[k][1])
    spy.ran_on.clear()
    with parallel_derivatives.threads(1):
        same(grad(z2, p2), want(of_grad.compiled, z2, p2))
        same(jac(z2, p2), want(of_jac.compiled, z2, p2))
    assert spy.ran_on == [threading.current_thread().name]


def test_the_modified_hessian_is_the_exact_one_with_absolute_eigenvalues():
    """What IPOPT is given with ``hessian="modified"``: the upper triangle of the
    compiled exact Hessian's V max(|Λ|, floor) Vᵀ, dense, positive definite, at random points
    and multipliers where the exact one is indefinite."""
    from solvers.modified_hessian import FLOOR
    from trajopt import symmetric
    p = problems.get("single_arm_reach")
    nlp, rng = p.nlp(), np.random.default_rng(6)
    exact = Ipopt(hessian="exact").nlpsol(p)[1].get_function("nlp_hess_l")
    modified = Ipopt(hessian="modified").nlpsol(p)[1].get_function("nlp_hess_l")
    n = nlp.z.numel()
    assert modified.sparsity_out(0) == ca.Sparsity.upper(n)
    for _ in range(3):
        args = [_random_point(nlp, rng), nlp.p_value, 1.0, rng.normal(size=nlp.g.numel())]
        h = np.array(ca.densify(exact(*args)))
        h = np.triu(h) + np.triu(h, 1).T
        assert np.linalg.eigvalsh(h).min() < 0
        m = np.array(ca.densify(modified(*args)))
        np.testing.assert_array_equal(m, np.triu(symmetric.absolute(h, FLOOR)))
        assert np.linalg.eigvalsh(np.triu(m) + np.triu(m, 1).T).min() > 0


@pytest.mark.parametrize("hessian", ["exact", "modified"])
def test_ipopt_from_the_default_guess_solves_single_arm_reach_in_few_iterations(hessian):
    p = problems.get("single_arm_reach")
    r = Ipopt(hessian=hessian, max_iterations=1000).solve(p)
    assert r.status == "Solve_Succeeded" and r.nit <= 100  # 35 and 22 measured
    m = p.metrics(r.x, torques=False)
    assert m["success"]
    assert m["violation"] <= 1e-8  # IPOPT's constr_viol_tol, on every row (was 7.7e-7)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["dual_arm_reactionless", "dual_arm_capture", "dual_arm_reach"])
def test_ipopt_from_the_default_guess_converges_on_the_dual_arm_scenarios(name):
    """IPOPT's own convergence test within 100 iterations (the cap is 1000), with the default
    (modified) Hessian; measured 43, 56 and 44 (the exact Hessian: 51, 72 and 64)."""
    p = problems.get(name)
    r = Ipopt(max_iterations=1000).solve(p)
    assert r.status == "Solve_Succeeded" and r.nit <= 100
    assert p.metrics(r.x, torques=False)["success"]


@pytest.mark.slow
def test_multistart_reports_every_start_of_dual_arm_reach():
    """Every start's IPOPT status and iterations are reported, and every start (the default
    guess, then two random starts near it) ends on IPOPT's own convergence test within 100
    iterations (the cap is 1000), with the exact Hessian of results/paper's multistart;
    measured 64, 47 and 38 (the modified Hessian: 44, 129 and 103, in the task's valley of
    optima)."""
    p = problems.get("dual_arm_reach")
    r = Ipopt(hessian="exact", multistart=3, max_iterations=1000).solve(p, seed=0)
    assert len(r.info["starts"]) == 3
    for start in r.info["starts"]:
        assert start["status"] == "Solve_Succeeded" and 0 < start["iterations"] <= 100
        assert start["violation"] == 0
    assert r.nit == sum(s["iterations"] for s in r.info["starts"])
    assert r.status == r.info["starts"][r.info["best_start"]]["status"]
    assert r.success and p.metrics(r.x, torques=False)["success"]


def test_hybrid_single_arm_reach_succeeds():
    p = problems.get("single_arm_reach")
    r = Hybrid(pso={"max_evaluations": 8000, "max_iterations": 10**6}).solve(p, seed=0)
    polish = r.info["ipopt"]
    assert polish.status == "Solve_Succeeded"
    assert r.info["kept"] == "ipopt" and r.f < r.info["pso"].f
    assert p.metrics(r.x, torques=False)["success"]


def test_hybrid_swarm_has_its_own_budget_unless_given_one():
    """No budget in ``pso`` (None counts as none, a preset sets none): 4,500 evaluations
    (solvers.hybrid.SWARM_BUDGET); any budget given replaces it, so a run given only iterations
    or only seconds is not cut short by the default."""
    budgets = ("max_iterations", "max_evaluations", "max_time")
    for pso in (None, {"max_evaluations": None}, {"preset": "paper"}):
        options = Hybrid(pso=pso).pso.options
        assert [(k, getattr(options, k)) for k in budgets if getattr(options, k) is not None] == [
            ("max_evaluations", 4_500)]
    for budget, value in (("max_iterations", 50), ("max_time", 5.0), ("max_evaluations", 900)):
        options = Hybrid(pso={budget: value, "swarm_size": 30}).pso.options
        assert getattr(options, budget) == value and options.swarm_size == 30
        assert [k for k in budgets if getattr(options, k) is not None] == [budget]
    with pytest.raises(ValueError, match="max_evaluations.*default swarm budget"):
        Hybrid(pso={"swarm_size": 20_000})
    with pytest.raises(ValueError, match=r"unknown ConstrainedPSO option\(s\) \['bogus'\]") as bad:
        Hybrid(pso={"bogus": 1})  # its own error, which names valid options, max_evaluations
    assert "default swarm budget" not in str(bad.value)  # among them: not the budget's fault


def test_hybrid_polish_options_join_the_callers():
    """The polish's own IPOPT options (solvers.hybrid.POLISH) stay unless the caller sets the
    same one; the caller's other IPOPT options are added, not put in their place."""
    assert Hybrid().ipopt.options.hessian == "exact"
    assert Hybrid().ipopt.options.ipopt_options == {"perturb_dec_fact": 0.1}
    assert Hybrid(ipopt={"ipopt_options": None}).ipopt.options.ipopt_options == {
        "perturb_dec_fact": 0.1}
    joined = Hybrid(ipopt={"hessian": "modified", "ipopt_options": {"max_cpu_time": 9.0}})
    assert joined.ipopt.options.hessian == "modified"
    assert joined.ipopt.options.ipopt_options == {"perturb_dec_fact": 0.1, "max_cpu_time": 9.0}
    mine = Hybrid(ipopt={"ipopt_options": {"perturb_dec_fact": 1 / 3}})
    assert mine.ipopt.options.ipopt_options == {"perturb_dec_fact": 1 / 3}
    assert Ipopt().options.ipopt_options is None  # the baseline keeps IPOPT's defaults
    with pytest.raises(ValueError, match="option ipopt_options must be a dict, got 3"):
        Hybrid(ipopt={"ipopt_options": 3})


def test_ipopt_on_planar_reach_reaches_the_grid_optimum():
    reference = json.loads(OPTIMUM.read_text())
    p = problems.get("planar_reach")
    r = Ipopt().solve(p, x0=np.array(reference["x"]) + 0.01)
    assert r.success and r.f == pytest.approx(reference["f"], rel=1e-6)


def test_hybrid_success_is_that_of_the_point_it_returns():
    """The path built on purpose: the swarm stage returns a successful point (the optimum of a
    tighter reach, e_p = 0.5 mm, which it is given as its whole swarm and budget); IPOPT from
    there stops at its 1-iteration cap at a better point. The hybrid keeps that point and reports
    its model §4 success (it used to report the cap)."""
    p = problems.get("planar_reach")
    start = Ipopt(compiled=False).solve(problems.get("planar_reach", position_tol=0.5e-3)).x
    assert p.metrics(start, torques=False)["success"]
    r = Hybrid(pso={"swarm_size": 2, "max_evaluations": 2},
               ipopt={"compiled": False, "max_iterations": 1}).solve(p, x0=[start, start], seed=0)
    np.testing.assert_array_equal(r.info["pso"].x, start)
    assert r.info["ipopt"].status == "Maximum_Iterations_Exceeded"
    assert r.info["kept"] == "ipopt" and r.f < r.info["pso"].f * (1 - 1e-3)  # not round-off
    assert r.success is True and p.metrics(r.x, torques=False)["success"] is True


def test_ipopt_reports_failure_honestly():
    p = problems.get("planar_reach")
    r = Ipopt(max_iterations=2).solve(p)
    assert not r.success and r.status == "Maximum_Iterations_Exceeded"
    assert "Maximum_Iterations_Exceeded" in r.message


@pytest.mark.slow
def test_pso_reaches_the_planar_optimum_in_most_seeds():
    """The default swarm reaches the grid optimum (on a joint limit) within 1e-3 in all 20
    seeds (f within 1e-7 relative of it; one seed of slack for another machine's rounding)."""
    reference = json.loads(OPTIMUM.read_text())["f"]
    p = problems.get("planar_reach")
    hits = 0
    for seed in range(20):
        r = ConstrainedPSO(max_iterations=10**9, max_evaluations=200_000).solve(p, seed=seed)
        hits += r.feasible and (r.f - reference) / reference <= 1e-3
    assert hits >= 19


@pytest.mark.slow
@pytest.mark.parametrize("name", ["dual_arm_reach", "dual_arm_capture"])
def test_hybrid_succeeds_on_the_dual_arm_scenarios(name):
    """From the PSO's best point IPOPT converges to a model §4 success (a first run also builds
    the problem's compiled derivatives: a few minutes)."""
    p = problems.get(name)
    r = Hybrid(ipopt={"max_iterations": 1000}).solve(p, seed=0)  # the swarm: 4,500
    assert r.info["ipopt"].status == "Solve_Succeeded"
    assert r.info["kept"] == "ipopt"
    assert p.metrics(r.x, torques=False)["success"]
