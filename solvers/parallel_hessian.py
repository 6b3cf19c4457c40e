"""IPOPT's Lagrangian Hessian with its compiled parts on two threads.

:class:`~problems.derivatives.HessianParts` splits ∇²L into the lifted values (ℓ, D), then
Tᵀ∇²L̃T and the kernels' curvatures, both of (z, p, ℓ, λ): two independent sums of comparable
cost. Called one after the other they take the whole Hessian's time on one processor while the
machine's other one idles (IPOPT and its derivatives are single-threaded). Here the curvatures
run on a worker thread while the caller runs Tᵀ∇²L̃T, each compiled Function called through
ctypes (which lets go of the GIL) on work arrays of its own, and the parts are summed as
:meth:`~problems.derivatives.HessianParts.assembled` sums them: the same numbers, to the bit
(a zero may lose its sign). Within a solve the problem's ``threads`` bound it (:func:`threads`).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import threading
from collections.abc import Callable, Iterator

import casadi as ca
import numpy as np

from problems.derivatives import HessianParts
from solvers.nlp_callback import NLPCallback, made
from trajopt.codegen import library_of


class CompiledCall:
    """A compiled Function (from :func:`~trajopt.codegen.compile_functions`) called through
    ctypes on dense-or-sparse inputs given as their nonzeros, with work arrays of its own (so
    one object serves one caller at a time)."""

    def __init__(self, fn: ca.Function) -> None:
        library = library_of(fn)
        if library is None:
            raise ValueError(f"{fn.name()} is not a compiled Function")
        lib = ctypes.CDLL(str(library))
        name = fn.name()
        self._f = getattr(lib, name)
        self._f.restype = ctypes.c_int
        self._f.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
        self._checkout = getattr(lib, f"{name}_checkout", None)
        self._release = getattr(lib, f"{name}_release", None)
        if self._release is not None:
            self._release.argtypes = [ctypes.c_int]
        self.nnz_in = [fn.nnz_in(i) for i in range(fn.n_in())]
        self.outputs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        self._arg = (ctypes.c_void_p * max(fn.sz_arg(), 1))()
        self._res = (ctypes.c_void_p * max(fn.sz_res(), 1))()
        for i, out in enumerate(self.outputs):
            self._res[i] = out.ctypes.data
        self._iw = np.zeros(max(fn.sz_iw(), 1), dtype=np.int64)
        self._w = np.zeros(max(fn.sz_w(), 1))
        self.name = name

    def __call__(self, inputs: list[np.ndarray]) -> list[np.ndarray]:
        """The outputs' nonzeros (arrays reused by the next call) for the inputs' nonzeros."""
        for i, (x, n) in enumerate(zip(inputs, self.nnz_in, strict=True)):
            if x.size != n or x.dtype != np.float64 or not x.flags.c_contiguous:
                raise ValueError(f"{self.name}: input {i} must be {n} contiguous doubles")
            self._arg[i] = x.ctypes.data
        mem = self._checkout() if self._checkout is not None else 0
        try:
            failed = self._f(self._arg, self._res, self._iw.ctypes.data, self._w.ctypes.data,
                             mem)
        finally:
            if self._release is not None:
                self._release(mem)
        if failed:
            raise RuntimeError(f"evaluating {self.name} failed")
        return self.outputs


class Worker:
    """One persistent daemon thread that runs a job while the caller runs another
    (:meth:`beside`), started by the first. Calls from several threads take turns; a forked
    child starts a thread of its own. With ``enabled`` False (:func:`threads`) the caller
    runs both."""

    def __init__(self) -> None:
        self.enabled = (os.cpu_count() or 1) >= 2
        self._forked()
        os.register_at_fork(after_in_child=self._forked)

    def _forked(self) -> None:
        """No thread yet (a forked child has none of its parent's, and its copy of the lock
        may be held by a parent thread that is not there)."""
        self._turn = threading.Lock()
        self._started = False

    def _start(self) -> None:
        self._go, self._done = threading.Event(), threading.Event()
        self._job, self._error = None, None
        threading.Thread(target=self._loop, name="trajopt-hessian", daemon=True).start()
        self._started = True

    def _loop(self) -> None:
        go, done = self._go, self._done
        while True:
            go.wait()
            go.clear()
            try:
                self._job()
            except BaseException as error:  # noqa: BLE001 (handed to the caller)
                self._error = error
            done.set()

    def beside(self, job: Callable[[], None], here: Callable[[], None]) -> None:
        """``job()`` on the worker while ``here()`` runs on this thread; returns when both
        have (an interrupt too waits for the job, which writes into its caller's arrays),
        raising ``here()``'s error, else ``job()``'s."""
        if not self.enabled:
            here()
            job()
            return
        with self._turn:
            if not self._started:
                self._start()
            self._job, self._error = job, None
            self._done.clear()
            self._go.set()
            try:
                here()
            finally:
                interrupted = None
                while True:
                    try:
                        self._done.wait()
                        break
                    except KeyboardInterrupt as error:
                        interrupted = error
                if interrupted is not None:
                    raise interrupted
            if self._error is not None:
                raise self._error


WORKER = Worker()
"""The worker thread that every parallel Hessian of the process shares."""


@contextlib.contextmanager
def threads(n: int | None) -> Iterator[None]:
    """Within it, the Hessians run their parts on two threads only if ``n`` (None: the
    machine's CPUs) is 2 or more: a solve within its problem's ``threads`` (IPOPT's solves take
    turns, so one solve's setting is not another's)."""
    enabled = WORKER.enabled
    WORKER.enabled = ((os.cpu_count() or 1) if n is None else n) >= 2
    try:
        yield
    finally:
        WORKER.enabled = enabled


def _scatter(part: ca.Sparsity, out: ca.Sparsity) -> tuple[np.ndarray, np.ndarray]:
    """Which of ``part``'s nonzeros are ``out``'s (a mask, in their order), and where in
    ``out``'s nonzeros they go."""
    def positions(sparsity: ca.Sparsity) -> np.ndarray:
        rows, cols = sparsity.get_triplet()
        return np.asarray(rows, dtype=np.intp) * out.size2() + np.asarray(cols, dtype=np.intp)

    where = np.full(out.size1() * out.size2(), -1, dtype=np.intp)
    where[positions(out)] = np.arange(out.nnz())
    at = where[positions(part)]
    return at >= 0, at[at >= 0]


class ParallelHessian(NLPCallback):
    """``nlp_hess_l`` (x, p, lam_f, lam_g) → triu ∇²L of the compiled ``lifted``, ``along``
    and ``curvatures`` of ``parts``: Tᵀ∇²L̃T on the calling thread, the curvatures on
    :data:`WORKER`'s, summed as ``sequential`` (their :meth:`HessianParts.assembled`) sums
    them."""

    def __init__(self, parts: HessianParts, lifted: ca.Function, along: ca.Function,
                 curvatures: list[ca.Function]) -> None:
        self.sequential = parts.assembled(lifted, along, curvatures)
        self.compiled = (lifted, along, list(curvatures))
        self.n_lifted = parts.n_lifted
        self._lifted = CompiledCall(lifted)
        self._along = CompiledCall(along)
        self._curvatures = [CompiledCall(c) for c in curvatures]
        out = self.sequential.sparsity_out(0)
        self._along_at = _scatter(along.sparsity_out(0), out)
        self._curvatures_at = [_scatter(c.sparsity_out(0), out) for c in curvatures]
        self._curvature = np.zeros(out.nnz())
        self._inputs = [np.zeros(self.sequential.nnz_in(i)) for i in range(4)]
        self._lock = threading.Lock()  # the work arrays serve one call at a time
        NLPCallback.__init__(self, f"nlp_hess_l_parallel_{len(made())}", self.sequential,
                             [out])

    @staticmethod
    def fits(parts: HessianParts, lifted: ca.Function, along: ca.Function,
             curvatures: list[ca.Function]) -> bool:
        """Whether the parts can be called apart: all compiled, with at least one curvature,
        ℓ passed on as ``lifted`` returns it, and (z, p, λ) dense."""
        functions = [lifted, along, *curvatures]
        if not curvatures or any(library_of(fn) is None for fn in functions):
            return False
        out = [lifted.sparsity_out(i) for i in range(lifted.n_out())]
        given = [along, *curvatures]
        lifted_in = [list(range(2, 2 + len(out)))] + \
            [list(range(2, 2 + parts.n_lifted))] * len(curvatures)
        for fn, positions in zip(given, lifted_in, strict=True):
            if fn.n_in() != len(positions) + 4:
                return False
            if any(fn.sparsity_in(k) != out[j] for j, k in enumerate(positions)):
                return False
            if not all(fn.sparsity_in(k).is_dense() for k in (0, 1, fn.n_in() - 2,
                                                              fn.n_in() - 1)):
                return False
        return True

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg: tuple, res: tuple) -> int:
        """Writes ∇²L's nonzeros into ``res[0]`` from the nonzeros of (x, p, lam_f, lam_g) in
        ``arg``: CasADi's buffers, read and written in place (a missing input is zero)."""
        with self._lock:
            inputs = [np.frombuffer(a, dtype=np.float64) if a is not None and len(a) else zero
                      for a, zero in zip(arg, self._inputs, strict=True)]
            if res[0] is not None and len(res[0]):
                self._evaluated(*inputs, np.frombuffer(res[0], dtype=np.float64))
        return 0

    def _evaluated(self, z: np.ndarray, p: np.ndarray, lam_f: np.ndarray,
                   lam_g: np.ndarray, out: np.ndarray) -> None:
        lifted = self._lifted([z, p])
        values = lifted[:self.n_lifted]
        curvature = self._curvature

        def curvatures() -> None:  # as assembled sums them: 0, + each kernel's in turn
            curvature.fill(0.0)
            for call, (keep, at) in zip(self._curvatures, self._curvatures_at, strict=True):
                curvature[at] += call([z, p, *values, lam_f, lam_g])[0][keep]

        def tangent() -> None:
            keep, at = self._along_at
            out.fill(0.0)
            out[at] = self._along([z, p, *lifted, lam_f, lam_g])[0][keep]

        WORKER.beside(curvatures, tangent)
        out += curvature


def assembled(parts: HessianParts, lifted: ca.Function, along: ca.Function,
              curvatures: list[ca.Function]) -> ca.Function:
    """The Hessian of the compiled parts: a :class:`ParallelHessian` where the parts fit it,
    else ``parts.assembled`` of them."""
    if ParallelHessian.fits(parts, lifted, along, curvatures):
        return ParallelHessian(parts, lifted, along, curvatures)
    return parts.assembled(lifted, along, curvatures)


def behind(fn: ca.Function) -> ParallelHessian | None:
    """The :class:`ParallelHessian` that ``fn`` calls (an nlpsol's ``get_function("nlp_hess_l")``),
    or None if it is another Function."""
    return next((h for h in made() if isinstance(h, ParallelHessian)
                 and h.name() == fn.name()), None)
