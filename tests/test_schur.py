"""trajopt.schur's LDLᵀ against numpy: solutions, inertia, singularity, threads, and IPOPT.

The matrices are IPOPT's KKT systems in structure (variables, and a slack and a multiplier per
inequality row, the rows dense or sparse in the variables, barrier terms from 1e-6 to 1e6,
δ_d zero or not) and general symmetric ones whose graph does not split into small blocks, with
zero diagonals that take 2 × 2 pivots. numpy's dense solve and eigenvalues are the reference.
"""

from __future__ import annotations

import numpy as np
import pytest

import problems
from solvers import Ipopt
from trajopt import schur


def _kkt(rng: np.random.Generator, nx: int, m: int, density: float = 1.0,
         regularised: bool = False) -> np.ndarray:
    """A dense copy of IPOPT's augmented system [[W, 0, Jᵀ], [0, Σ, −I], [J, −I, −δ]]."""
    n = nx + 2 * m
    w = rng.normal(size=(nx, nx))
    j = rng.normal(size=(m, nx)) * (rng.uniform(size=(m, nx)) < density)
    a = np.zeros((n, n))
    a[:nx, :nx] = w + w.T
    s, y = nx + np.arange(m), nx + m + np.arange(m)
    a[s, s] = 10.0 ** rng.uniform(-6, 6, m)
    a[y, s] = a[s, y] = -1.0
    a[y, y] = -1e-8 if regularised else 0.0
    a[nx + m:, :nx], a[:nx, nx + m:] = j, j.T
    return a


def _triplets(a: np.ndarray, structure: np.ndarray, rng: np.random.Generator
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One triangle of ``structure``'s entries (some given as their transpose, some split in
    two duplicates), and their values in ``a``."""
    rows, cols = np.nonzero(np.tril(structure))
    values = a[rows, cols]
    split = rng.choice(rows.size, size=min(5, rows.size), replace=False)
    rows, cols = np.append(rows, rows[split]), np.append(cols, cols[split])
    values = np.append(values, values[split] / 2)
    values[split] /= 2
    flip = rng.uniform(size=rows.size) < 0.3
    rows[flip], cols[flip] = cols[flip], rows[flip].copy()
    return rows, cols, values


def _check(a: np.ndarray, structure: np.ndarray, rng: np.random.Generator) -> None:
    f = schur.Factor(a.shape[0], *_triplets(a, structure, rng))
    assert f.status == 0
    assert f.negative == int(np.sum(np.linalg.eigvalsh(a) < 0))
    b = rng.normal(size=a.shape[0])
    x = f.solve(b)
    scale = np.abs(a).max() * np.abs(x).max() + np.abs(b).max()
    assert np.abs(a @ x - b).max() <= 1e-13 * scale


@pytest.mark.parametrize("density", [1.0, 0.3])
def test_kkt_systems_solve_with_numpys_inertia(density):
    """Dense and sparse rows, with and without δ_d: the structure (every entry of the pattern,
    zeros on the multipliers' diagonal included) splits into the variables and 2 × 2 blocks."""
    rng = np.random.default_rng(1)
    for trial in range(12):
        nx, m = int(rng.integers(2, 45)), int(rng.integers(1, 200))
        a = _kkt(rng, nx, m, density, regularised=trial % 2 == 1)
        structure = a != 0
        structure[np.diag_indices(a.shape[0])] = True
        _check(a, structure, rng)


def test_a_scenario_sized_kkt_system():
    """dual_arm_reach's size: 42 variables, 795 rows dense in them."""
    rng = np.random.default_rng(2)
    a = _kkt(rng, 42, 795)
    structure = a != 0
    structure[np.diag_indices(a.shape[0])] = True
    _check(a, structure, rng)


def test_general_symmetric_matrices_with_two_by_two_pivots():
    """Patterns that do not split into small blocks (one dense block, or all of it heavy),
    half the diagonal zero."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(1, 90))
        a = rng.normal(size=(n, n)) * (rng.uniform(size=(n, n)) < 0.3)
        a = a + a.T
        a[np.diag_indices(n)] *= rng.uniform(size=n) < 0.5
        if np.abs(np.linalg.eigvalsh(a)).min() < 1e-8:
            a += 1e-3 * np.eye(n)
        _check(a, np.ones((n, n), dtype=bool), rng)


def test_singular_matrices_are_reported():
    """The pattern of a KKT system with values that make it singular: a variable's row zero,
    IFLAG 3 (rank n − 1) with the other eigenvalues' signs; a light block singular on its own
    (a slack's coupling to its multiplier zero, or a block singular but for rounding), IFLAG
    −5, as MA27 flags a singular matrix, for IPOPT to perturb."""
    rng = np.random.default_rng(4)
    a = _kkt(rng, 5, 30)
    structure = a != 0
    structure[np.diag_indices(a.shape[0])] = True
    zero_row = a.copy()
    zero_row[2, :] = zero_row[:, 2] = 0.0
    f = schur.Factor(a.shape[0], *_triplets(zero_row, structure, rng))
    assert (f.status, f.negative) == (3, int(np.sum(np.linalg.eigvalsh(zero_row) < -1e-12)))
    cut = a.copy()
    cut[5, 35] = cut[35, 5] = 0.0
    assert schur.Factor(a.shape[0], *_triplets(cut, structure, rng)).status == -5
    # a block singular in exact arithmetic whose elimination leaves a pivot of rounding's size
    # (~1e-17 of its terms): -5 too, not a Schur complement of 1e17 with IFLAG 0
    g = rng.normal(size=(40, 40))
    rounded = np.zeros((43, 43))
    rounded[:40, :40] = g @ g.T + 40 * np.eye(40)
    rounded[40:, 40:] = [[0.0, 0.3, 0.0], [0.3, 0.7, 0.1], [0.0, 0.1, 0.0]]
    rounded[40, 0] = rounded[0, 40] = rounded[42, 1] = rounded[1, 42] = 1.0
    assert schur.Factor(43, *_triplets(rounded, rounded != 0, rng)).status == -5


def test_factorisations_on_four_threads_give_the_serial_bits():
    """No state outside the arrays: four threads factorising and solving at once."""
    from tests.test_threads import hammer
    rng = np.random.default_rng(5)
    cases = []
    for _ in range(4):
        a = _kkt(rng, 30, 150)
        structure = a != 0
        structure[np.diag_indices(a.shape[0])] = True
        cases.append((a.shape[0], *_triplets(a, structure, rng), rng.normal(size=a.shape[0])))

    def solved(i: int) -> tuple[int, np.ndarray]:
        n, rows, cols, values, b = cases[i % 4]
        return i % 4, schur.Factor(n, rows, cols, values).solve(b)

    alone = [solved(i)[1] for i in range(4)]
    for k, x in (r for per_thread in hammer(solved, n_threads=4, calls=10) for r in per_thread):
        np.testing.assert_array_equal(x, alone[k])


@pytest.mark.parametrize("task", ["single_arm_reach", "dual_arm_reach"])
def test_ipopt_with_the_schur_solver_plans_to_success(task):
    """IPOPT (the schur solver its default) passes its own convergence test with either
    Hessian, at SPEC success, to the objective MUMPS reaches (Φ_int in deg²: within 1e-3 of
    it, or both below 1e-6 in the valley of dual_arm_reach)."""
    p = problems.get(task)
    for hessian in ("modified", "exact"):
        mumps = Ipopt(hessian=hessian, linear_solver="mumps").solve(p)
        ours = Ipopt(hessian=hessian).solve(p)
        assert ours.status == "Solve_Succeeded" and ours.success
        assert abs(ours.f - mumps.f) <= max(1e-3 * abs(mumps.f), 1e-6)


def test_ipopt_loads_the_library_it_is_given(monkeypatch):
    """The option reaches IPOPT: with ``hsllib`` naming no library, IPOPT rejects it."""
    real = schur.ipopt_options()
    monkeypatch.setattr(schur, "ipopt_options", lambda: {**real, "hsllib": "/nonexistent.so"})
    result = Ipopt(linear_solver="schur").solve(problems.get("single_arm_reach"))
    assert result.status == "Invalid_Option" and not result.success


def test_ipopt_says_which_solver_needs_no_compiler(monkeypatch):
    """Without the library (no C compiler), the default KKT solver fails before any solve and
    the error names the option that needs none."""
    monkeypatch.setattr(schur, "_built", lambda: (None, "no C compiler"))
    with pytest.raises(RuntimeError, match=r"no C compiler.*linear_solver='mumps'"):
        Ipopt().prepare(problems.get("single_arm_reach"))
