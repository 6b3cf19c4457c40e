"""The constrained PSO (model §5): its rules one by one, reproducibility, budgets, benchmarks."""

from __future__ import annotations

import numpy as np
import pytest

import problems
from problems.benchmarks import BENCHMARKS
from solvers import ConstrainedPSO, Ipopt
from solvers.feasibility import best_index, better, violation, worst_index
from solvers.pso import inertia_weight, keep_in_box, pso_step


def sphere(n: int = 3, shift: float = 0.3) -> problems.Problem:
    """min Σ (x − shift)² on [−1, 1]^n with x₀ ≥ 0.5: optimum 0.04 + (n−1)·0 at x = (0.5, 0.3…)."""
    return problems.from_functions(lambda X: ((X - shift) ** 2).sum(axis=1),
                                   lambda X: (0.5 - X[:, :1]), [-1.0] * n, [1.0] * n)


def test_deb_rules():
    f = np.array([1.0, 2.0, 0.5, 9.0])
    v = np.array([0.0, 0.0, 0.3, 0.1])
    # feasible beats infeasible whatever the objective; feasible pair by f; infeasible by V
    assert better(f[0], v[0], f[2], v[2]) and not better(f[2], v[2], f[0], v[0])
    assert better(f[0], v[0], f[1], v[1]) and not better(f[1], v[1], f[0], v[0])
    assert better(f[3], v[3], f[2], v[2]) and not better(f[2], v[2], f[3], v[3])
    assert not better(f[0], v[0], f[0], v[0])  # strict
    assert best_index(f, v) == 0 and worst_index(f, v) == 2
    assert best_index(f[2:], v[2:]) == 1  # all infeasible: lowest violation
    # at an ε-level of 0.2 the V = 0.1 point counts as feasible and loses on objective
    assert better(f[0], v[0], f[3], v[3], eps=0.2) and not better(f[3], v[3], f[0], v[0], 0.2)
    assert best_index(f, v, eps=0.35) == 2
    np.testing.assert_array_equal(violation([[0.5, -1.0, 2.0], [-1.0, -2.0, 1e-9]], tol=1e-6),
                                  [2.5, 0.0])
    np.testing.assert_array_equal(violation([[1.0, 1.0]], scale=np.array([2.0, 0.5])), [2.5])


def test_pure_update_step():
    rng = np.random.default_rng(0)
    x, v, pb, gb = rng.normal(size=(4, 5, 3))
    r1, r2 = rng.random((2, 5, 3))
    x1, v1 = pso_step(x, v, pb, gb[0], 0.7, 1.5, 1.5, r1, r2, np.full(3, 10.0))
    expected = 0.7 * v + 1.5 * r1 * (pb - x) + 1.5 * r2 * (gb[0] - x)
    np.testing.assert_allclose(v1, expected)
    np.testing.assert_allclose(x1, x + expected)
    _, v2 = pso_step(x, v, pb, gb[0], 0.7, 1.5, 1.5, r1, r2, np.full(3, 0.1))
    assert np.abs(v2).max() <= 0.1


@pytest.mark.parametrize("mode", ["clamp", "reflect"])
def test_box_handling(mode):
    lower, upper = np.zeros(2), np.ones(2)
    x, v = keep_in_box(np.array([[1.5, -0.25]]), np.array([[0.7, -0.5]]), lower, upper, mode)
    if mode == "clamp":
        np.testing.assert_allclose(x, [[1.0, 0.0]])
        np.testing.assert_allclose(v, [[0.0, 0.0]])
    else:
        np.testing.assert_allclose(x, [[0.5, 0.25]])
        np.testing.assert_allclose(v, [[-0.7, 0.5]])


@pytest.mark.parametrize("mode", ["clamp", "reflect"])
def test_every_evaluated_point_is_inside_the_box(mode):
    seen = []

    def objective(X):
        seen.append(X.copy())
        return (X**2).sum(axis=1)

    p = problems.from_functions(objective, None, [-1.0, 2.0, -5.0], [1.0, 3.0, 5.0])
    ConstrainedPSO(max_iterations=60, boundary=mode, v_max=1.0).solve(p, seed=3)
    X = np.vstack(seen)
    assert np.all(X >= p.lower) and np.all(X <= p.upper)
    assert np.any(X == p.lower) or mode == "reflect"


def test_inertia_weight_follows_the_success_rate():
    assert inertia_weight(0.0, 0.4, 0.9) == 0.4 and inertia_weight(1.0, 0.4, 0.9) == 0.9
    r = ConstrainedPSO(max_iterations=80).solve(sphere(), seed=1)
    h = r.history
    np.testing.assert_allclose(h["w"], 0.4 + 0.5 * h["success_rate"])
    assert h["success_rate"][0] > h["success_rate"][-20:].mean()  # fewer successes later


def test_same_seed_same_history_and_callback_stops():
    p = BENCHMARKS["g06"].problem()
    a = ConstrainedPSO(max_iterations=120).solve(p, seed=42)
    b = ConstrainedPSO(max_iterations=120).solve(p, seed=42)
    c = ConstrainedPSO(max_iterations=120).solve(p, seed=43)
    for key in a.history:
        np.testing.assert_array_equal(a.history[key], b.history[key])
    np.testing.assert_array_equal(a.x, b.x)
    assert not np.array_equal(a.history["f"], c.history["f"])
    seen = []
    r = ConstrainedPSO(max_iterations=120, callback=lambda res: seen.append(res.nit)
                       or res.nit >= 7).solve(p, seed=42)
    assert r.status == "callback" and r.nit == 7 and seen == list(range(1, 8))
    np.testing.assert_array_equal(r.history["f"], a.history["f"][:7])


def test_stopping_rules():
    p = sphere()
    r = ConstrainedPSO(max_time=0.3).solve(p, seed=0)
    assert r.status == "max_time" and 0.3 <= r.wall_time < 2.0
    r = ConstrainedPSO(target=0.0401).solve(p, seed=0)
    assert r.status == "target" and r.f <= 0.0401 and r.feasible
    flat = problems.from_functions(lambda X: np.zeros(len(X)), None, [0.0], [1.0])
    r = ConstrainedPSO(max_iterations=10**6, stall_window=15).solve(flat, seed=0)
    assert r.status == "stall" and r.nit == 15


def test_x0_initial_swarm_and_penalty_mode():
    p = sphere()
    best = np.array([[0.5, 0.3, 0.3]])
    r = ConstrainedPSO(max_iterations=1).solve(p, x0=best, seed=0)
    assert r.f == pytest.approx(0.04) and r.feasible
    r = ConstrainedPSO(max_iterations=1, initial_swarm=best).solve(p, x0=best + 0.1, seed=0)
    assert r.f == pytest.approx(0.04) and r.feasible
    with pytest.raises(ValueError, match="have 3 rows, more than swarm_size 2"):
        ConstrainedPSO(swarm_size=2, initial_guess=False, initial_swarm=best,
                       max_iterations=1).solve(p, x0=np.vstack([best, best]))
    r = ConstrainedPSO(max_iterations=200, constraint_handling="penalty").solve(p, seed=0)
    assert r.feasible and r.f == pytest.approx(0.04, abs=1e-3)


def test_infeasible_problem_is_reported_infeasible():
    impossible = problems.from_functions(lambda X: X[:, 0], lambda X: 2.0 - X, [0.0], [1.0])
    r = ConstrainedPSO(max_iterations=50).solve(impossible, seed=0)
    assert not r.feasible and not r.success
    assert r.violation == pytest.approx(1.0) and "infeasible" in r.message


@pytest.mark.parametrize("name", ["g04", "g06", "g08", "g11", "g24", "welded_beam"])
def test_benchmark_subset(name):
    bench = BENCHMARKS[name]
    for seed in range(2):
        r = ConstrainedPSO(max_evaluations=100_000, target=bench.f_star + 1e-5).solve(
            bench.problem(), seed=seed)
        assert bench.solved(r.x), (seed, r.f, bench.f_star)


def test_bad_options():
    with pytest.raises(ValueError, match="valid options.*swarm_size"):
        ConstrainedPSO(swarm=10)
    cases = [({"swarm_size": 1}, "swarm_size.*1"), ({"max_evaluations": -5}, "max_evaluations"),
             ({"max_iterations": 0}, "max_iterations"), ({"w_min": 0.9, "w_max": 0.4}, "w_min"),
             ({"v_max": 0.0}, "v_max"), ({"constraint_handling": "death"},
                                         "constraint_handling"),
             ({"c1": float("nan")}, "c1"), ({"max_time": -1.0}, "max_time"),
             ({"callback": 3}, "callback"), ({"repair": "yes"}, "repair"),
             ({"preset": "fast"}, "preset"), ({"max_evaluations": 39}, "max_evaluations.*39")]
    for options, message in cases:
        with pytest.raises(ValueError, match=message):
            ConstrainedPSO(**options)
    p = sphere()
    with pytest.raises(ValueError, match="x0 must have shape"):
        ConstrainedPSO().solve(p, x0=np.zeros((2, 5)))
    with pytest.raises(ValueError, match="valid options"):
        Ipopt(maxiter=3)
    with pytest.raises(ValueError, match="x0 must have shape"):
        Ipopt().solve(problems.get("planar_reach"), x0=np.zeros(7))


def test_progress_bar(capsys):
    ConstrainedPSO(max_iterations=5, progress=True).solve(sphere(), seed=0)
    assert "pso" in capsys.readouterr().err
