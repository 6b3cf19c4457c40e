"""Evaluate a CasADi Function on a batch in one threaded call, with no per-call conversion."""

from __future__ import annotations

import os
import threading

import casadi as ca
import numpy as np

from trajopt import pool
from trajopt.codegen import library_of
from trajopt.pool import ThreadedBatch

CHUNK = 4096  # points per C call: between calls Python sees Ctrl-C (a call takes ≲ 0.1 s)


class BatchedFunction:
    """``fn`` mapped over batches, bound once per batch size to numpy buffers.

    Each argument is passed as an (m, nnz) array whose rows are the column-major nonzeros of one
    input, or as one row that every point shares (a problem's parameters); each result comes
    back as an (m, nnz) array, a fresh copy. Inputs must be dense; m is the first input's.
    A compiled ``fn`` on several threads runs on the persistent pool of :mod:`trajopt.pool`,
    any other on CasADi's threaded map. Batches larger than :data:`CHUNK` points are evaluated
    in pieces of that size (the same bits: each point is evaluated alone).

    Safe to call from any number of threads at once, with the bits of a single caller: every
    thread binds buffers of its own (CasADi's buffers hold the work arrays the call releases the
    GIL over), and the pool lets one batch run at a time.

    Args:
        fn: the Function of one sample (compiled or not).
        threads: threads of the map (default: the number of CPUs).
        use_pool: False for CasADi's threaded map even where the pool could run.
    """

    def __init__(self, fn: ca.Function, threads: int | None = None,
                 use_pool: bool = True) -> None:
        self.fn = fn
        self.threads = threads or os.cpu_count() or 1
        self._local = threading.local()
        library = library_of(fn) if self.threads > 1 and use_pool else None
        self._pooled = ThreadedBatch(fn, library, self.threads) \
            if library is not None and pool.available() else None

    @property
    def pooled(self) -> bool:
        """Whether batches of more than one point run on the thread pool (else on CasADi's
        threaded map, or in the caller's thread)."""
        return self._pooled is not None

    def bind(self, m: int) -> tuple:
        """This thread's buffer for batches of m points, bound to arrays of its own."""
        bound = self._local.__dict__.setdefault("bound", {})
        if m not in bound:
            mapped = self.fn.map(m, "thread", self.threads) if m > 1 else self.fn
            buffer, run = mapped.buffer()
            args = [np.zeros(mapped.nnz_in(i)) for i in range(mapped.n_in())]
            res = [np.zeros(mapped.nnz_out(i)) for i in range(mapped.n_out())]
            for i, a in enumerate(args):
                buffer.set_arg(i, memoryview(a))
            for i, r in enumerate(res):
                buffer.set_res(i, memoryview(r))
            bound[m] = (buffer, run, args, res)  # the buffer must outlive its arrays' use
        return bound[m]

    def __call__(self, *inputs: np.ndarray) -> list[np.ndarray]:
        m = inputs[0].shape[0]
        if m > CHUNK:
            pieces = [self(*(x[i:i + CHUNK] if len(x) == m else x for x in inputs))
                      for i in range(0, m, CHUNK)]
            return [np.concatenate(parts) for parts in zip(*pieces, strict=True)]
        if m > 1 and self._pooled is not None:
            return self._pooled(*inputs)
        _, run, args, res = self.bind(m)
        for a, x in zip(args, inputs, strict=True):
            x = np.asarray(x, dtype=float)
            a[:] = np.broadcast_to(x.reshape(len(x), -1), (m, a.size // m)).reshape(-1)
        run()
        return [r.reshape(m, -1).copy() for r in res]
