"""IPOPT's KKT systems solved through their structure (``schur.c``, behind MA27's interface).

An interior-point KKT system for n variables and m inequality rows has n + 2m rows: each row's
slack and multiplier form a 2 × 2 block that touches only its row's variables. With rows dense
in the variables (every clearance row of a scenario depends on every control point) a general
sparse solver amalgamates these blocks into large dense fronts; ``schur.c`` eliminates each
block exactly and factorises the dense n × n Schur complement, with Bunch–Kaufman pivoting in
both and the inertia IPOPT asks for. IPOPT loads it as its MA27 (``linear_solver ma27``,
``hsllib`` the library's path: :func:`ipopt_options`). Built without contraction or
reassociation: the same bits on every x86-64.
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import numpy as np

from trajopt.codegen import build_own, open_ctypes

FLAGS = ("-O3", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror")
"""-O3: the Schur update's row loops vectorise; without contraction or reassociation they keep
the bits of -O2."""


@functools.cache
def _built() -> tuple[Path | None, str]:
    """(the library's path, built once into the kernel cache, or None; why it is None)."""
    def load(lib: Path) -> Path | None:
        return lib if open_ctypes(lib) is not None else None

    return build_own("schur", FLAGS, load)


def library() -> Path:
    """The library's path, built (or loaded from the cache) at the first call; a RuntimeError
    saying why when it cannot be built."""
    path, why = _built()
    if path is None:
        raise RuntimeError(f"the KKT solver trajopt/schur.c is not available: {why}")
    return path


def ipopt_options() -> dict:
    """The IPOPT options that make it solve its KKT systems with this library."""
    return {"linear_solver": "ma27", "hsllib": str(library()),
            "linear_system_scaling": "none"}


class Factor:
    """The LDLᵀ of a symmetric matrix given by one triangle's triplets (0-based; duplicates
    summed), through the library's MA27 routines as IPOPT calls them: ``status`` (MA27's
    IFLAG: 0, or 3 singular, -5 a light block singular, -1 a structure that does not split),
    ``negative`` (eigenvalues below zero), :meth:`solve`."""

    def __init__(self, n: int, rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> None:
        lib = ctypes.CDLL(str(library()))
        self._lib, self.n = lib, int(n)
        self._irn = np.ascontiguousarray(rows, dtype=np.int32) + 1
        self._icn = np.ascontiguousarray(cols, dtype=np.int32) + 1
        values = np.ascontiguousarray(values, dtype=np.float64)
        if not self._irn.shape == self._icn.shape == values.shape or self._irn.ndim != 1:
            raise ValueError("rows, cols and values must be 1-D arrays of one length, got "
                             f"{self._irn.shape}, {self._icn.shape}, {values.shape}")
        nz = self._irn.size
        self._icntl, self._cntl = np.zeros(30, np.int32), np.zeros(5)
        lib.ma27id_(_p(self._icntl), _p(self._cntl))
        self._ikeep, iw1 = np.zeros(3 * self.n, np.int32), np.zeros(2 * self.n, np.int32)
        info, ops = np.zeros(20, np.int32), ctypes.c_double()
        self._n, self._nz, self._nsteps = ctypes.c_int(self.n), ctypes.c_int(nz), ctypes.c_int()
        iw, liw = np.zeros(1, np.int32), ctypes.c_int(1)
        lib.ma27ad_(_r(self._n), _r(self._nz), _p(self._irn), _p(self._icn), _p(iw), _r(liw),
                    _p(self._ikeep), _p(iw1), _r(self._nsteps), _r(ctypes.c_int(0)),
                    _p(self._icntl), _p(self._cntl), _p(info), _r(ops))
        self.status, self.negative = int(info[0]), 0
        if self.status < 0:
            return
        self._a = np.zeros(int(info[4]))
        self._a[:nz] = values
        self._iw = np.zeros(int(info[5]), np.int32)
        self._la, self._liw = ctypes.c_int(self._a.size), ctypes.c_int(self._iw.size)
        self._maxfrt = ctypes.c_int()
        lib.ma27bd_(_r(self._n), _r(self._nz), _p(self._irn), _p(self._icn), _p(self._a),
                    _r(self._la), _p(self._iw), _r(self._liw), _p(self._ikeep),
                    _r(self._nsteps), _r(self._maxfrt), _p(iw1), _p(self._icntl),
                    _p(self._cntl), _p(info))
        self.status, self.negative = int(info[0]), int(info[14])

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x with A x = b (a factorisation whose ``status`` is 0)."""
        if self.status != 0:
            raise ValueError(f"the factorisation failed (IFLAG {self.status})")
        x = np.array(b, dtype=np.float64)
        if x.shape != (self.n,):
            raise ValueError(f"b must have shape ({self.n},), got {x.shape}")
        w = np.zeros(max(self._maxfrt.value, 1))
        iw1, info = np.zeros(max(self._nsteps.value, 1), np.int32), np.zeros(20, np.int32)
        self._lib.ma27cd_(_r(self._n), _p(self._a), _r(self._la), _p(self._iw), _r(self._liw),
                          _p(w), _r(self._maxfrt), _p(x), _p(iw1), _r(self._nsteps),
                          _p(self._icntl), _p(info))
        return x


def _p(a: np.ndarray) -> ctypes.c_void_p:
    return ctypes.c_void_p(a.ctypes.data)


def _r(value: ctypes.c_int | ctypes.c_double) -> ctypes._Pointer:
    return ctypes.byref(value)
