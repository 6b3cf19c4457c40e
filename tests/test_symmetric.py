"""trajopt.symmetric (EISPACK's tred2/tql2 in C) against LAPACK, and the absolute-value
modification against its definition."""

from __future__ import annotations

import numpy as np
import pytest

from trajopt import symmetric


def test_the_c_library_is_what_runs_where_there_is_a_compiler():
    """Without it numpy's eigh stands in (with a warning), and the tests below would pass on
    it too."""
    from trajopt import codegen
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler")
    assert symmetric.prepare() and symmetric._library() is not None


def test_a_sweep_that_does_not_converge_is_nan_not_half_done():
    """Entries whose sums overflow: every convergence test fails, and the cap says so."""
    a = np.array([[1e308, 1e308], [1e308, -1e308]])
    d, v = symmetric.eigh(a)
    assert np.isnan(d).all() and np.isnan(v).all()


def _symmetric(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.normal(size=(n, n))
    return a + a.T


@pytest.mark.parametrize("n", [1, 2, 3, 7, 42, 61])
def test_eigenpairs_reconstruct_the_matrix_and_match_lapack(n):
    """V Λ Vᵀ = A and VᵀV = I to rounding, and the eigenvalues of LAPACK's dsyevd."""
    a = _symmetric(np.random.default_rng(n), n)
    d, v = symmetric.eigh(a)
    scale = np.abs(a).max()
    np.testing.assert_allclose(v @ np.diag(d) @ v.T, a, rtol=0, atol=1e-14 * n * scale)
    np.testing.assert_allclose(v.T @ v, np.eye(n), rtol=0, atol=1e-14 * n)
    np.testing.assert_allclose(np.sort(d), np.linalg.eigvalsh(a), rtol=0,
                               atol=1e-14 * n * scale)


def test_only_the_lower_triangle_is_read():
    rng = np.random.default_rng(1)
    a = _symmetric(rng, 9)
    garbage = np.tril(a) + np.triu(rng.normal(size=(9, 9)), 1)
    garbage[0, 5] = np.nan
    for x, y in zip(symmetric.eigh(garbage), symmetric.eigh(a), strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(symmetric.absolute(garbage, 1e-8), symmetric.absolute(a, 1e-8))


def test_repeated_and_zero_eigenvalues():
    np.testing.assert_array_equal(symmetric.eigh(np.zeros((3, 3)))[0], np.zeros(3))
    d, v = symmetric.eigh(np.diag([1.0, 1.0, 1.0, 2.0]))
    np.testing.assert_array_equal(np.sort(d), [1.0, 1.0, 1.0, 2.0])
    np.testing.assert_allclose(v.T @ v, np.eye(4), atol=1e-15)


def test_a_nan_or_an_infinity_gives_nan_everywhere():
    for bad in (np.nan, np.inf):
        a = np.eye(3)
        a[1, 0] = a[0, 1] = bad
        d, v = symmetric.eigh(a)
        assert np.isnan(d).all() and np.isnan(v).all()
        assert np.isnan(symmetric.absolute(a, 1e-8)).all()


def test_absolute_flips_negative_eigenvalues_and_keeps_the_eigenvectors():
    """V max(|Λ|, floor) Vᵀ from LAPACK's eigenpairs, to rounding; a positive definite matrix
    (above the floor) is returned unchanged, to rounding."""
    rng = np.random.default_rng(2)
    a = _symmetric(rng, 42)
    w, u = np.linalg.eigh(a)
    floor = 1e-8 * max(1.0, np.abs(w).max())
    expected = (u * np.maximum(np.abs(w), floor)) @ u.T
    m = symmetric.absolute(a, 1e-8)
    np.testing.assert_allclose(m, expected, rtol=0, atol=1e-13 * np.abs(a).max())
    np.testing.assert_array_equal(m, m.T)
    assert np.linalg.eigvalsh(m).min() > 0
    spd = a @ a.T + np.eye(42)
    np.testing.assert_allclose(symmetric.absolute(spd, 1e-8), spd, rtol=0,
                               atol=1e-13 * np.abs(spd).max())


def test_the_floor_is_relative_to_the_largest_eigenvalue():
    m = symmetric.absolute(np.diag([-4.0, 0.0, 1e-12]), 1e-3)
    np.testing.assert_allclose(np.sort(np.diag(m)), [4e-3, 4e-3, 4.0], rtol=1e-15)
    np.testing.assert_allclose(symmetric.absolute(np.diag([0.0, 1e-4]), 1e-2),
                               np.diag([1e-2, 1e-2]), rtol=1e-15)  # max(1, ·) below 1


def test_input_is_not_modified_and_bad_shapes_are_named():
    a = _symmetric(np.random.default_rng(3), 5)
    before = a.copy()
    symmetric.eigh(a)
    symmetric.absolute(a, 1e-8)
    np.testing.assert_array_equal(a, before)
    with pytest.raises(ValueError, match=r"a must be a square matrix, got shape \(2, 3\)"):
        symmetric.absolute(np.zeros((2, 3)), 1e-8)
    with pytest.raises(ValueError, match="floor must be positive, got 0.0"):
        symmetric.absolute(a, 0.0)
