"""A compiled Function evaluated over a batch by a persistent pool of C threads (``pool.c``).

CasADi's ``map(m, "thread", k)`` starts k threads at every call. On the 2-CPU machine a batch of
40 points of ``dual_arm_reach`` then runs barely faster on two threads than on one: waking the
second processor and its cold caches cost about as much as half the batch. The pool's workers
live as long as the process. After a batch they wait for the next one awake for
:data:`SPIN_US` µs (spinning for the first 50 µs, then yielding the processor to any other
thread that wants it, so that processes sharing the machine lose little), then sleep on a
condition variable. The calling thread takes its share of the points too, and the call releases
the GIL (ctypes). Each point is evaluated by the same code with its own work arrays (and its own
memory slot, for Functions that keep state), so the results do not depend on the number of
threads. Batches from several Python threads take turns; a call that cannot start another
thread runs on those it has.

A forked child has none of its parent's threads: it starts its own workers (``pthread_atfork``).
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import casadi as ca
import numpy as np

from trajopt.codegen import build_library, open_ctypes

SPIN_US = 1000  # how long an idle worker waits awake before it sleeps, µs


@functools.cache
def _pool() -> ctypes.CDLL | None:
    """The pool's library (built once into the kernel cache); None when it cannot be built."""
    source = Path(__file__).with_name("pool.c").read_text()
    header = Path(__file__).with_name("pool.h").read_text()
    flags = ("-O2", "-pthread", "-Wall", "-Wextra", "-Werror",
             f"-DTP_SPIN_US={float(SPIN_US)!r}")
    library, _ = build_library("trajopt_pool", source, flags, open_ctypes, {"pool.h": header})
    if library is not None:
        p, i32, i64 = ctypes.c_void_p, ctypes.c_int, ctypes.c_longlong
        library.tp_run.argtypes = [p, p, p, i32, i32, i32, p, p, i32, p, p, i64, i64, i64, i64]
        library.tp_run.restype = i32
    return library


class ThreadedBatch:
    """``fn`` (compiled, from ``library``) over batches on ``threads`` threads of the pool.

    Args:
        fn: a Function loaded from ``library`` by :func:`~trajopt.codegen.compile_functions`.
        library: its shared library.
        threads: threads per call, the caller's included (≥ 2).
    """

    def __init__(self, fn: ca.Function, library: Path, threads: int) -> None:
        pool = _pool()
        if pool is None:
            raise OSError("the thread pool could not be built")
        self._run = pool.tp_run
        lib = ctypes.CDLL(str(library))
        name = fn.name()
        self._symbols = [ctypes.cast(getattr(lib, s), ctypes.c_void_p) if hasattr(lib, s)
                         else None for s in (name, f"{name}_checkout", f"{name}_release")]
        if self._symbols[0] is None:
            raise OSError(f"{library} has no function {name}")
        self.threads = threads
        self.n_in, self.n_out = fn.n_in(), fn.n_out()
        self.nnz_in = [fn.nnz_in(i) for i in range(self.n_in)]
        self.nnz_out = [fn.nnz_out(i) for i in range(self.n_out)]
        i64 = ctypes.c_longlong
        self._nnz_out = (i64 * self.n_out)(*self.nnz_out)
        self._sizes = (fn.sz_arg(), fn.sz_res(), fn.sz_iw(), fn.sz_w())

    def __call__(self, *inputs: np.ndarray) -> list[np.ndarray]:
        """The outputs at the rows of the first input; any other input of one row is shared
        by every point (read in place, not copied)."""
        m = inputs[0].shape[0]
        ins = [np.ascontiguousarray(x, dtype=float).reshape(-1, n)
               for x, n in zip(inputs, self.nnz_in, strict=True)]
        strides = [n if len(x) == m else 0 for x, n in zip(ins, self.nnz_in, strict=True)]
        outs = [np.empty((m, n)) for n in self.nnz_out]
        ptr = ctypes.c_void_p
        status = self._run(*self._symbols, self.threads, m, self.n_in,
                           (ptr * self.n_in)(*[x.ctypes.data for x in ins]),
                           (ctypes.c_longlong * self.n_in)(*strides),
                           self.n_out, (ptr * self.n_out)(*[r.ctypes.data for r in outs]),
                           self._nnz_out, *self._sizes)
        if status:
            raise RuntimeError(f"evaluating a batch of {m} points failed")
        return outs


def available() -> bool:
    """Whether the pool can run here (its library builds)."""
    return _pool() is not None
