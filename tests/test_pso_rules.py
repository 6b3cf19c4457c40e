"""The constrained PSO's promises: honest feasibility, budgets used in full, the repair step, the
paper preset (model §5), reproducibility with the derivative-based additions."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

import problems
from problems.benchmarks import CEC2006
from solvers import ConstrainedPSO, local
from solvers.evaluation import Evaluations
from solvers.local import MARGIN, polish, repair, repair_step
from solvers.pso import DEFAULT_ITERATIONS, DEFAULTS, PRESETS


def boundary_problem() -> problems.Problem:
    """min x₀ + x₁ on [0, 1]² s.t. x₀ ≥ 0.5 and x₁ ≥ 0.25: optimum 0.75 on both constraints."""
    return problems.from_functions(lambda X: X.sum(axis=1),
                                   lambda X: np.column_stack([0.5 - X[:, 0], 0.25 - X[:, 1]]),
                                   [0.0, 0.0], [1.0, 1.0])


def circle(jacobian: bool) -> problems.Problem:
    """min x₀ on [−2, 2]² s.t. ‖x‖² ≤ 1 and x₁ ≥ 0.5, with or without the exact Jacobian."""

    def constraints(X):
        return np.column_stack([(X**2).sum(axis=1) - 1, 0.5 - X[:, 1]])

    def derivatives(X):
        dG = np.zeros((len(X), 2, 2))
        dG[:, 0, :] = 2 * X
        dG[:, 1, 1] = -1.0
        return np.tile([1.0, 0.0], (len(X), 1)), dG

    return problems.from_functions(lambda X: X[:, 0], constraints, [-2.0, -2.0], [2.0, 2.0],
                                   jacobian=derivatives if jacobian else None)


@pytest.mark.parametrize("options", [{}, {"preset": "paper"},
                                     {"constraint_handling": "penalty"}])
def test_tolerance_is_not_room_to_trade(options):
    """With a generous feasibility_tol the returned point still meets every constraint without
    slack (the old swarm returned points 1e-3 on the wrong side, with f below the optimum)."""
    for seed in range(3):
        r = ConstrainedPSO(feasibility_tol=1e-3, max_evaluations=8_000, **options).solve(
            boundary_problem(), seed=seed)
        _, G = boundary_problem().evaluate(r.x)
        assert np.all(G <= 0) and r.violation == 0 and r.maxcv == 0
        assert r.f >= 0.75 and r.feasible


def test_a_strictly_feasible_point_beats_any_almost_feasible_one():
    """The one strictly feasible point of the initial swarm is returned, although the others
    are within the tolerance and far better in objective."""
    p = boundary_problem()
    seen = []

    def objective(X):
        seen.append(X.copy())
        return X.sum(axis=1)

    q = problems.from_functions(objective, lambda X: np.column_stack(
        [0.5 - X[:, 0], 0.25 - X[:, 1]]), p.lower, p.upper)
    start = np.array([[0.9, 0.9]] + [[0.5 - 1e-7, 0.25 - 1e-7]] * 9)
    r = ConstrainedPSO.paper(swarm_size=10, max_iterations=1,
                             mutation=False).solve(q, x0=start, seed=0)
    X = np.vstack(seen)
    _, G = q.evaluate(X)
    strictly = np.all(G <= 0, axis=1)
    assert r.maxcv == 0 and r.f == pytest.approx(X[strictly].sum(axis=1).min())


def test_violation_and_maxcv_are_reported():
    impossible = problems.from_functions(lambda X: X[:, 0], lambda X: np.column_stack(
        [2.0 - X[:, 0], 1.5 - X[:, 0]]), [0.0], [1.0])
    r = ConstrainedPSO(max_iterations=30).solve(impossible, seed=0)
    # best point x = 1: violations 1 and 0.5, sum 1.5, largest 1
    assert r.x[0] == pytest.approx(1.0)
    assert r.violation == pytest.approx(1.5) and r.maxcv == pytest.approx(1.0)
    assert not r.feasible and not r.success and "largest 1)" in r.message


@pytest.mark.parametrize("preset", ["default", "paper"])
def test_an_evaluation_budget_alone_is_used_in_full(preset):
    """max_evaluations alone is not cut short by the default iteration count (300 × 40 =
    12,000 evaluations before)."""
    p = problems.from_functions(lambda X: ((X - 0.3) ** 2).sum(axis=1), None, [-1.0] * 3,
                                [1.0] * 3)
    r = ConstrainedPSO(preset=preset, max_evaluations=20_000).solve(p, seed=0)
    assert r.status == "max_evaluations"
    assert 20_000 - 40 < r.nfev <= 20_000 and r.nit > DEFAULT_ITERATIONS


def test_a_time_budget_alone_is_not_cut_by_iterations():
    p = problems.from_functions(lambda X: (X**2).sum(axis=1), None, [-1.0], [1.0])
    r = ConstrainedPSO.paper(swarm_size=4, max_time=1.0).solve(p, seed=0)
    assert r.status == "max_time" and r.nit > DEFAULT_ITERATIONS
    assert ConstrainedPSO().options.max_iterations == DEFAULT_ITERATIONS


def test_derivatives_are_charged_to_the_budget():
    """Exact Jacobian rows cost n + 1 evaluations each; the budget covers both kinds."""
    p = circle(jacobian=True)
    r = ConstrainedPSO(max_evaluations=6_000, repair_probability=0.5,
                       exact_jacobian=True).solve(p, seed=1)
    assert r.njev > 0 and 6_000 - 40 < r.nfev + 3 * r.njev <= 6_000
    fd = ConstrainedPSO(max_evaluations=6_000, repair_probability=0.5,
                        exact_jacobian=True).solve(circle(False), seed=1)
    assert fd.njev == 0 and 6_000 - 40 < fd.nfev <= 6_000  # no Jacobian: differences
    off = ConstrainedPSO(max_evaluations=6_000, repair_probability=0.5).solve(p, seed=1)
    assert off.njev == 0 and 6_000 - 40 < off.nfev <= 6_000  # the default: differences


def test_finite_differences_match_the_exact_jacobian():
    X = np.array([[0.3, -0.7], [1.5, 0.2]])
    exact, approx = (Evaluations(circle(j), None, None, None, 0.0) for j in (True, False))
    F, _, G = exact.evaluate(X)
    for a, b in zip(exact.jacobian(X, F, G), approx.jacobian(X, F, G), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)
    assert approx.nfev == 2 * 2 and exact.njev == 2  # n evaluations per point


def test_repair_step_lands_on_linear_constraints():
    """On linear constraints one Gauss–Newton step reaches the violated rows exactly (a margin
    inside) by the least-norm move; satisfied rows do not count."""
    J = np.array([[1.0, 2.0, 0.0], [0.0, 1.0, 1.0], [1.0, 0.0, 0.0]])
    G = np.array([0.5, 0.2, -1.0])
    dx = repair_step(G, J)
    np.testing.assert_allclose(J[:2] @ dx + G[:2], -MARGIN, atol=1e-12)
    np.testing.assert_allclose(dx, np.linalg.lstsq(J[:2], -(G[:2] + MARGIN), rcond=None)[0],
                               atol=1e-15)


@pytest.mark.parametrize("jacobian", [True, False])
def test_repair_lowers_the_violation(jacobian):
    """Random points of [−2, 2]² outside the unit disc or below x₁ = 0.5: three Gauss–Newton
    trials lower the violation of nearly all (by a factor > 1000 at the median) and never raise
    it; ten bring all but a few to strict feasibility. Exact Jacobian or finite differences."""
    p = circle(jacobian)
    ev = Evaluations(p, None, None, None, 0.0)
    X = np.random.default_rng(0).uniform(p.lower, p.upper, (50, 2))
    F, V, G = ev.evaluate(X)
    infeasible = V > 0
    assert infeasible.sum() == 47
    X3, _, V3, _ = repair(ev, X, F, V, G, 3, p.lower, p.upper)
    assert np.all(V3 <= V) and (V3[infeasible] < V[infeasible]).sum() >= 45
    assert np.median(V3[infeasible] / V[infeasible]) < 1e-3
    np.testing.assert_array_equal(X3[~infeasible], X[~infeasible])
    X10, _, V10, _ = repair(ev, X, F, V, G, 10, p.lower, p.upper)
    _, G_check = p.evaluate(X10)
    assert np.all(V10 <= V3) and np.all(G_check < 0, axis=1).sum() >= 47


def test_same_seed_same_history_with_every_addition():
    p = CEC2006["g11"].problem()
    a, b = (ConstrainedPSO(max_evaluations=30_000).solve(p, seed=5) for _ in range(2))
    assert a.njev == b.njev and a.nfev == b.nfev
    for key in a.history:
        np.testing.assert_array_equal(a.history[key], b.history[key])
    np.testing.assert_array_equal(a.x, b.x)


def test_paper_preset_is_model_section_5():
    paper = ConstrainedPSO.paper()
    o = paper.options
    assert paper.name == "pso-paper" and ConstrainedPSO(preset="paper").options == o
    assert (o.swarm_size, o.max_iterations, o.c1, o.c2, o.w_min, o.w_max,
            o.v_max) == (40, 300, 1.49445, 1.49445, 0.4, 0.9, 0.2)
    assert (o.constraint_handling, o.stagnation_window, o.reseed_share) == \
        ("feasibility", 20, 0.2)
    assert not (o.repair or o.local_search or o.restarts or o.adaptive_mutation)
    assert ConstrainedPSO.paper(swarm_size=12).options.swarm_size == 12
    assert set(PRESETS["paper"]) < set(DEFAULTS)


def test_paper_preset_rules_on_a_run():
    """Plain Deb's rules (ε = 0) throughout; w = w_min + (w_max − w_min)·P_s; the swarm is the
    only cost of an iteration except at every K-th iteration without a better gbest, when the
    worst particle becomes a mutant of gbest and 20% of the others are re-seeded."""
    flat = problems.from_functions(lambda X: np.zeros(len(X)), None, [0.0] * 2, [1.0] * 2)
    r = ConstrainedPSO.paper(max_iterations=70, swarm_size=10).solve(flat, seed=0)
    per_iteration = np.diff(np.concatenate([[10], r.history["nfev"]]))
    np.testing.assert_array_equal(np.flatnonzero(per_iteration != 10) + 1, [20, 40, 60])
    assert set(per_iteration) == {10, 10 + 1 + 2}
    g06 = CEC2006["g06"].problem()
    r = ConstrainedPSO.paper(max_iterations=100).solve(g06, seed=0)
    assert np.all(r.history["epsilon"] == 0) and r.njev == 0
    np.testing.assert_allclose(r.history["w"], 0.4 + 0.5 * r.history["success_rate"])


def test_paper_mutation_is_gaussian_around_gbest():
    """The paper's mutant: gbest + N(0, (mutation_scale · width)²) per dimension."""
    seen = []

    def objective(X):
        seen.append(X.copy())
        return np.zeros(len(X))

    flat = problems.from_functions(objective, None, [-100.0] * 3, [100.0] * 3)
    ConstrainedPSO.paper(max_iterations=400, swarm_size=10, mutation_scale=0.01,
                         stagnation_window=1, reseed_share=0.0).solve(flat, seed=0)
    mutants = np.vstack([X for X in seen if len(X) == 1])
    # with a flat objective gbest is particle 0's first position throughout
    steps = mutants - seen[0][0]
    assert len(steps) == 400
    assert np.std(steps) == pytest.approx(2.0, rel=0.1) and abs(np.mean(steps)) < 0.2


@pytest.mark.slow
@pytest.mark.parametrize("name", ["g03", "g05", "g10", "g13", "g17", "g21", "g23"])
def test_default_swarm_solves_hard_cec_problems(name):
    """Equality-constrained and badly scaled CEC 2006 problems, by the competition's criterion,
    default options, ≤ 500,000 evaluations."""
    bench = CEC2006[name]
    for seed in range(2):
        r = ConstrainedPSO(max_evaluations=500_000, target=bench.f_star + 1e-4).solve(
            bench.problem(), seed=seed)
        assert bench.solved(r.x), (seed, bench.error(r.x))


def test_local_search_steps_its_last_iterate_onto_the_feasible_set():
    """One SLSQP iteration from (0, 0.7) on the circle problem goes to the box edge x₀ = −2,
    outside the disc; the Gauss–Newton repair that follows brings it back inside, so the local
    search returns a strictly feasible point better than its start (f = 0)."""
    p = circle(jacobian=True)
    ev = Evaluations(p, None, None, None, 0.0)
    found = polish(ev, np.array([0.0, 0.7]), p.lower, p.upper, 1)
    _, G = p.evaluate(found.x)
    assert np.all(G < 0) and found.v == 0
    assert found.f < -0.5  # the disc's left half: f* = −√0.75 ≈ −0.866


def spy_on_slsqp(monkeypatch, fail_first: bool = False) -> list[tuple[np.ndarray, float]]:
    """Record (start, objective at the start) of each SLSQP call of the local search; with
    ``fail_first`` its first call raises as SLSQP does when it breaks down."""
    calls = []
    real = local.minimize

    def minimize(fun, x0, **options):
        calls.append((np.array(x0, dtype=float), float(fun(x0))))
        if fail_first and len(calls) == 1:
            raise ValueError("SLSQP broke down")
        return real(fun, x0, **options)

    monkeypatch.setattr(local, "minimize", minimize)
    return calls


def test_local_search_repairs_an_infeasible_start_before_slsqp(monkeypatch):
    """From (1.5, 1.5), outside the disc, SLSQP starts at the Gauss–Newton repair's strictly
    feasible point and reaches the optimum (−√0.75, 0.5) from there, in one search."""
    calls = spy_on_slsqp(monkeypatch)
    p = circle(jacobian=True)
    found = polish(Evaluations(p, None, None, None, 0.0), np.array([1.5, 1.5]), p.lower,
                   p.upper, 50)
    assert len(calls) == 1
    _, G = p.evaluate(calls[0][0])
    assert np.all(G < 0)
    assert found.v == 0 and found.f == pytest.approx(-np.sqrt(0.75), abs=1e-8)


def test_local_search_falls_back_to_the_constraints_alone(monkeypatch):
    """Outside a disc (‖x‖ ≥ 1), min x₀ from (0.3, 0.2) with the repair switched off and the
    first SLSQP breaking down: nothing feasible has been evaluated, so SLSQP runs once more
    with a zero objective and lands outside the disc (its linearisation of 1 − ‖x‖²
    overestimates, so the step is strictly feasible)."""
    calls = spy_on_slsqp(monkeypatch, fail_first=True)
    monkeypatch.setattr(local, "REPAIR_STEPS", 0)

    def derivatives(X):
        return np.tile([1.0, 0.0], (len(X), 1)), -2 * X[:, None, :]

    p = problems.from_functions(lambda X: X[:, 0], lambda X: 1 - (X**2).sum(axis=1)[:, None],
                                [-2.0, -2.0], [2.0, 2.0], jacobian=derivatives)
    found = polish(Evaluations(p, None, None, None, 0.0), np.array([0.3, 0.2]), p.lower,
                   p.upper, 20)
    assert len(calls) == 2
    np.testing.assert_array_equal(calls[1][0], [0.3, 0.2])  # the best point: the start
    assert calls[0][1] == pytest.approx(0.3) and calls[1][1] == 0.0
    assert found.v == 0 and np.sum(found.x**2) > 1


def test_aggregate_is_positive_when_a_row_is_and_inactive_far_from_zero():
    """A = Σ max(0, g + m)² − m²: −m² while every row is below −m; 0 for one row at 0 (the
    others below −m), positive as soon as any row is above 0; its gradient matches central
    differences."""
    m = 1.5
    value, weights = local.aggregate(np.full(7, -2.0), m)
    assert value == -m * m and not weights.any()
    assert local.aggregate(np.array([0.0, -4.0, -9.0]), m)[0] == 0.0
    rng = np.random.default_rng(0)
    for g in rng.uniform(-3.0, 0.1, (200, 20)):  # A ≤ 0 keeps every row feasible
        assert local.aggregate(g, m)[0] > 0 or g.max() <= 0
    g = rng.uniform(-2.0, 0.0, 50)
    h = 1e-6
    numeric = [(local.aggregate(g + h * e, m)[0] - local.aggregate(g - h * e, m)[0]) / (2 * h)
               for e in np.eye(g.size)]
    np.testing.assert_allclose(local.aggregate(g, m)[1], numeric, atol=1e-7)
    assert local.aggregate(np.append(g, np.nan), m)[0] == np.inf


def polygon(rows: int) -> problems.Problem:
    """min −x₀ − x₁ in a regular polygon of inradius 1: rows 5 (a_i·x − 1) ≤ 0 with normals
    a_i at angles 2πi/rows (a multiple of 8, so one of them is at 45°: f* = −√2 on that edge)."""
    angles = 2 * np.pi * np.arange(rows) / rows
    normals = np.column_stack([np.cos(angles), np.sin(angles)])

    def derivatives(X):
        return np.tile([-1.0, -1.0], (len(X), 1)), np.broadcast_to(5 * normals,
                                                                   (len(X), rows, 2))

    return problems.from_functions(lambda X: -X.sum(axis=1), lambda X: 5 * (X @ normals.T - 1),
                                   [-2.0, -2.0], [2.0, 2.0], jacobian=derivatives)


def spy_on_rows(monkeypatch) -> list[tuple]:
    """(the constraint SLSQP is given, its start, its result) of each call of the local search."""
    calls = []
    real = local.minimize

    def minimize(fun, x0, **options):
        found = real(fun, x0, **options)
        calls.append((options["constraints"][0], np.array(x0, dtype=float), found))
        return found

    monkeypatch.setattr(local, "minimize", minimize)
    return calls


def test_local_search_aggregates_the_far_rows_and_keeps_them_feasible(monkeypatch):
    """From the centre of a 160-gon every row is 5 below zero: SLSQP sees one aggregate row,
    which keeps it strictly inside, by its own steps (the rows around the optimal edge share
    its margin). A second search from there sees the rows now near one by one, with the
    aggregate's Jacobian that of its value, and reaches f* = −√2; with screening off, one
    search does."""
    p = polygon(160)
    assert p.n_con > local.SCREENED_ROWS
    calls = spy_on_rows(monkeypatch)
    first = polish(Evaluations(p, None, None, None, 0.0), np.zeros(2), p.lower, p.upper, 100)
    rows, _, found = calls[0]
    assert len(calls) == 1 and rows["fun"](np.zeros(2)).size == 1
    assert found.status == 0 and np.all(p.evaluate(found.x)[1] < 0)  # SLSQP's, not a repair's
    assert first.v == 0 and -np.sqrt(2) + 0.01 < first.f < -1.0  # held off the optimal edge
    second = polish(Evaluations(p, None, None, None, 0.0), first.x, p.lower, p.upper, 100)
    rows, start, _ = calls[1]
    assert 1 < rows["fun"](start).size < p.n_con
    h = 1e-7
    numeric = np.column_stack([(rows["fun"](start + h * e) - rows["fun"](start - h * e)) / (2 * h)
                               for e in np.eye(2)])
    np.testing.assert_allclose(rows["jac"](start), numeric, rtol=1e-6, atol=1e-6)
    assert second.v == 0 and second.f == pytest.approx(-np.sqrt(2), abs=1e-8)
    monkeypatch.setattr(local, "SCREENED_ROWS", p.n_con)
    every = polish(Evaluations(p, None, None, None, 0.0), np.zeros(2), p.lower, p.upper, 100)
    assert calls[2][0]["fun"](np.zeros(2)).size == p.n_con
    assert every.v == 0 and every.f == pytest.approx(-np.sqrt(2), abs=1e-8)


@pytest.mark.parametrize("period", [0.0, 0.2])
def test_local_search_runs_every_period_without_stagnation(period):
    """With stagnation out of reach, the local search runs only by local_period (its Jacobians
    are the run's only ones with repair off) and then reaches the optimum (−√0.75, 0.5)."""
    r = ConstrainedPSO(max_evaluations=4_000, repair=False, stagnation_window=10**6,
                       local_period=period, exact_jacobian=True).solve(circle(jacobian=True),
                                                                       seed=0)
    assert (r.njev > 0) == (period > 0)
    if period:
        assert r.violation == 0 and r.f - (-np.sqrt(0.75)) < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize(("name", "seed"), [
    ("dual_arm_reach", 0), ("dual_arm_capture", 0), ("single_arm_reach", 0),
    # seeds 4, 5 and 9 ended outside Φ_f ≤ 0.1° (violation 1.5 to 53) before the local search
    # repaired its start and searched on the constraints alone when it found nothing feasible
    ("dual_arm_reactionless", 0), ("dual_arm_reactionless", 4),
    ("dual_arm_reactionless", 5),
    # found no feasible point by 50,000 evaluations (Φ_f 5.5° against 0.1°) while the local
    # search linearised the rows within 15 cm of activity, not 2.5 cm (solvers.local.NEAR)
    ("dual_arm_reactionless", 9)])
def test_default_swarm_solves_the_scenarios(name, seed):
    """Issue 9's target on some seeds (experiments/bench_scenarios runs ten): model §4 success
    within 50,000 evaluations, and Φ_int ≤ 1 deg² on dual_arm_reach."""
    p = problems.get(name)
    r = ConstrainedPSO(max_evaluations=50_000).solve(p, seed=seed)
    m = p.metrics(r.x, torques=False)
    assert m["success"], m
    if name == "dual_arm_reach":
        assert m["phi_int"] <= np.radians(1.0) ** 2


def test_same_seed_same_run_whatever_the_blas_threads():
    """The repair's least squares and SLSQP round differently with the BLAS thread count; the
    swarm pins it, so a run does not depend on the machine's or a Dask worker's setting."""
    p = problems.get("planar_reach")
    runs = []
    for threads in (1, 2):
        with threadpool_limits(limits=threads, user_api="blas"):
            runs.append(ConstrainedPSO(max_iterations=10).solve(p, seed=0))
    np.testing.assert_array_equal(runs[0].x, runs[1].x)
    np.testing.assert_array_equal(runs[0].history["f"], runs[1].history["f"])
    swarm_alone = 40 * 11 + 10  # the moves and one mutation per iteration: the rest is the
    assert runs[0].nfev == runs[1].nfev > 2 * swarm_alone  # repair's and local search's
