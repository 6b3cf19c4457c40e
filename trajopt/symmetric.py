"""Symmetric eigendecomposition with the same bits on every x86-64 (``symmetric.c``).

LAPACK's ``dsyevd`` (numpy's ``eigh``) runs on the BLAS kernels that OpenBLAS picks for the
processor, whose sums are ordered differently: its last bits, and every iterate of a solver that
uses them, would follow the machine. ``symmetric.c`` is EISPACK's tred2/tql2 in scalar C built
without contraction, whose arithmetic IEEE 754 rounds exactly. Without a C compiler
numpy's ``eigh`` stands in (with a warning, once), with the processor's bits.
"""

from __future__ import annotations

import ctypes
import functools
import warnings

import numpy as np

from trajopt.codegen import build_own, open_ctypes

FLAGS = ("-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror")


@functools.cache
def _built() -> tuple[ctypes.CDLL | None, str]:
    """(the library, built once into the kernel cache, or None; why it is None)."""
    library, why = build_own("symmetric", FLAGS, open_ctypes)
    if library is None:
        return None, why
    p, i32 = ctypes.c_void_p, ctypes.c_int
    library.ts_eigen.argtypes = [i32, p, p, p]
    library.ts_absolute.argtypes = [i32, p, ctypes.c_double, p]
    library.ts_eigen.restype = library.ts_absolute.restype = i32
    return library, ""


def prepare() -> bool:
    """Build (or load from the cache) the C library now, rather than at the first
    decomposition; whether it is there."""
    return _built()[0] is not None


def _library() -> ctypes.CDLL | None:
    library, why = _built()
    if library is None:
        _warn_fallback(why)
    return library


@functools.cache
def _warn_fallback(why: str) -> None:
    warnings.warn(f"trajopt.symmetric's C library is not available ({why}): symmetric "
                  "eigendecompositions use numpy's eigh, whose last bits follow the processor's "
                  "BLAS kernels", RuntimeWarning, stacklevel=4)


def _square(a: np.ndarray, name: str) -> np.ndarray:
    a = np.array(a, dtype=float, order="C")  # a copy: the C code works in place
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"{name} must be a square matrix, got shape {a.shape}")
    return a


def eigh(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (unsorted) and orthonormal eigenvectors (columns) of the symmetric matrix
    whose lower triangle is that of ``a`` (as LAPACK's ``'L'``); NaN everywhere if that
    triangle holds a NaN or an infinity."""
    v = _square(a, "a")
    n = v.shape[0]
    lib = _library()
    if lib is None:
        return np.linalg.eigh(v)  # its lower triangle too
    d, e = np.empty(n), np.empty(n)
    lib.ts_eigen(n, v.ctypes.data, d.ctypes.data, e.ctypes.data)
    return d, v


def absolute(a: np.ndarray, floor: float) -> np.ndarray:
    """The symmetric matrix of ``a``'s lower triangle with its eigenvalues λ replaced by
    max(|λ|, floor · max(1, max |λ|)): the same eigenvectors, positive definite for a floor
    > 0 (Greenstadt's modification of a Newton step's Hessian). NaN everywhere if that
    triangle holds a NaN or an infinity."""
    if not floor > 0:
        raise ValueError(f"floor must be positive, got {floor!r}")
    m = _square(a, "a")
    n = m.shape[0]
    lib = _library()
    if lib is None:
        w, v = np.linalg.eigh(m)
        w = np.abs(w)
        w = np.maximum(w, floor * max(1.0, w.max(initial=0.0)))
        return (v * w) @ v.T
    work = np.empty(2 * n + n * n)
    lib.ts_absolute(n, m.ctypes.data, float(floor), work.ctypes.data)
    return m
