"""IPOPT's derivatives with their compiled parts on two threads.

IPOPT and its derivatives are single-threaded: called one after the other they leave the
machine's other processor idle. At each point it accepts IPOPT asks for ∇f, then ∂g/∂x, then
∇²L (:class:`Iterate`): at the ∇f call the caller computes ∇f and the Hessian's lifted values
(ℓ, D) while a worker thread computes ∂g/∂x, which the next call reads. The Hessian
(:class:`~problems.derivatives.HessianParts`) is, once (ℓ, D) are known, two independent sums
of comparable cost, Tᵀ∇²L̃T and the kernels' curvatures (:class:`ParallelHessian`): the
curvatures run on the worker while the caller runs Tᵀ∇²L̃T. Each compiled Function is called
through ctypes (which lets go of the GIL) on work arrays of its own, and the Hessian's parts are
summed as :meth:`~problems.derivatives.HessianParts.assembled` sums them: the same numbers as
the compiled Functions called one after the other, to the bit (a zero may lose its sign).
Within a solve the problem's ``threads`` bound it (:func:`threads`).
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
        threading.Thread(target=self._loop, name="trajopt-derivatives", daemon=True).start()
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
"""The worker thread that every parallel derivative of the process shares."""


@contextlib.contextmanager
def threads(n: int | None) -> Iterator[None]:
    """Within it, the derivatives run their parts on two threads only if ``n`` (None: the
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


def _same(a: np.ndarray, b: np.ndarray | None) -> bool:
    """Whether ``a`` has ``b``'s bits."""
    return b is not None and a.tobytes() == b.tobytes()


def _write(outputs: list[np.ndarray], res: list[np.ndarray | None]) -> None:
    """Each output into its buffer in ``res`` (None: not asked for)."""
    for out, r in zip(outputs, res, strict=True):
        if r is not None:
            r[:] = out


class Iterate:
    """∇f and ∂g/∂x (IPOPT's ``grad_f``, ``jac_g``: (x, p) → (f, ∇f), (g, ∂g/∂x)) and the
    Hessian's ``lifted`` values at the point of the last ∇f call: ∂g/∂x computed on
    :data:`WORKER` during that call, read by the next ones at the same (x, p) bits (at any
    other point, computed then). One object per NLP's compiled derivatives; calls from several
    threads take turns."""

    def __init__(self, grad_f: ca.Function, jac_g: ca.Function, lifted: ca.Function) -> None:
        self._grad, self._jac = CompiledCall(grad_f), CompiledCall(jac_g)
        self._lifted = CompiledCall(lifted)
        self._x: np.ndarray | None = None  # the point whose ∂g/∂x and (ℓ, D) are held
        self._p: np.ndarray | None = None
        self._lock = threading.Lock()

    def gradient(self, x: np.ndarray, p: np.ndarray, res: list[np.ndarray | None]) -> None:
        """(f, ∇f) at (x, p) into ``res``; ∂g/∂x and (ℓ, D) there made ready."""
        with self._lock:
            x, p = x.copy(), p.copy()  # CasADi's buffers may change before the next call
            self._x = self._p = None
            ready = []

            def job() -> None:
                try:
                    self._jac([x, p])
                    ready.append(True)
                except RuntimeError:  # jacobian() computes it again, and raises there
                    pass

            def here() -> None:
                _write(self._grad([x, p]), res)
                self._lifted([x, p])

            WORKER.beside(job, here)
            if ready:
                self._x, self._p = x, p

    def jacobian(self, x: np.ndarray, p: np.ndarray, res: list[np.ndarray | None]) -> None:
        """(g, ∂g/∂x) at (x, p) into ``res``: the ones made ready, or computed now."""
        with self._lock:
            if not (_same(x, self._x) and _same(p, self._p)):
                self._x = self._p = None
                self._jac([x, p])
            _write(self._jac.outputs, res)

    def lifted(self, x: np.ndarray, p: np.ndarray) -> list[np.ndarray] | None:
        """Copies of the lifted values (ℓ, D) made ready at (x, p), or None."""
        with self._lock:
            if _same(x, self._x) and _same(p, self._p):
                return [a.copy() for a in self._lifted.outputs]
            return None


class IterateCallback(NLPCallback):
    """IPOPT's ``grad_f`` (``gradient``) or ``jac_g``, ``like``'s signature, from ``iterate``."""

    def __init__(self, like: ca.Function, iterate: Iterate, gradient: bool) -> None:
        self.compiled, self.iterate = like, iterate
        self._read = iterate.gradient if gradient else iterate.jacobian
        self._inputs = [np.zeros(like.nnz_in(i)) for i in range(like.n_in())]
        NLPCallback.__init__(self, f"{like.name()}_iterate_{len(made())}", like)

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg: tuple, res: tuple) -> int:
        """Writes the outputs' nonzeros into ``res`` from the nonzeros of (x, p) in ``arg``:
        CasADi's buffers, read and written in place (a missing input is zero)."""
        x, p = (np.frombuffer(a, dtype=np.float64) if a is not None and len(a) else zero
                for a, zero in zip(arg, self._inputs, strict=True))
        self._read(x, p, [np.frombuffer(r, dtype=np.float64) if r is not None and len(r)
                          else None for r in res])
        return 0


class ParallelHessian(NLPCallback):
    """``nlp_hess_l`` (x, p, lam_f, lam_g) → triu ∇²L of the compiled ``lifted``, ``along``
    and ``curvatures`` of ``parts``: Tᵀ∇²L̃T on the calling thread, the curvatures on
    :data:`WORKER`'s, summed as ``sequential`` (their :meth:`HessianParts.assembled`) sums
    them; the lifted values those of ``iterate`` where it holds them for (x, p)."""

    def __init__(self, parts: HessianParts, lifted: ca.Function, along: ca.Function,
                 curvatures: list[ca.Function], iterate: Iterate) -> None:
        self.iterate = iterate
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
        lifted = self.iterate.lifted(z, p)
        if lifted is None:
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


def derivatives(parts: HessianParts, grad_f: ca.Function, jac_g: ca.Function,
                lifted: ca.Function, along: ca.Function, curvatures: list[ca.Function]
                ) -> list[ca.Function]:
    """IPOPT's ``grad_f``, ``jac_g`` and ``hess_lag`` of the compiled Functions: from one
    :class:`Iterate` and a :class:`ParallelHessian` where they fit them (every one compiled),
    else the gradient and the Jacobian as they are and ``parts.assembled`` of the Hessian's
    parts."""
    if not ParallelHessian.fits(parts, lifted, along, curvatures) or \
            library_of(grad_f) is None or library_of(jac_g) is None:
        return [grad_f, jac_g, parts.assembled(lifted, along, curvatures)]
    iterate = Iterate(grad_f, jac_g, lifted)
    return [IterateCallback(grad_f, iterate, gradient=True),
            IterateCallback(jac_g, iterate, gradient=False),
            ParallelHessian(parts, lifted, along, curvatures, iterate)]


def behind(fn: ca.Function) -> NLPCallback | None:
    """The :class:`ParallelHessian` or :class:`IterateCallback` that ``fn`` is (an nlpsol's
    ``get_function("nlp_hess_l")``, ``"nlp_grad_f"`` or ``"nlp_jac_g"``), or None if it is
    another Function."""
    return next((h for h in made() if isinstance(h, ParallelHessian | IterateCallback)
                 and h.name() == fn.name()), None)
