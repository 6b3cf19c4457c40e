"""One set of BLAS kernels on every x86-64 processor, chosen before any BLAS library loads.

numpy, scipy and CasADi (under IPOPT's MUMPS) each bring an OpenBLAS that picks its kernels for
the processor it finds: the same dot product is summed in another order on an AVX-512 Xeon than
on an AVX2 EPYC, and a swarm or an IPOPT run amplifies that last bit into another result. OpenBLAS
reads ``OPENBLAS_CORETYPE`` when it loads; :func:`pin` sets it to :data:`CORETYPE` on every
processor with AVX2 (and FMA), and the thread count to one (a threaded BLAS rounds with its
thread count, and the problems here are small: threads only spin). ``import trajopt`` (which the
packages ``problems``, ``solvers`` and ``experiments`` do first) calls it, so it holds in every
process of the project — the command line, its workers and Dask tasks — as long as numpy is not
loaded before; :func:`state` says what was in force, and runs record it.

The generic SSE3 kernels (``Prescott``), which every x86-64 processor runs, made IPOPT and the
swarm three times slower on ``dual_arm_reach``; a processor without AVX2 keeps its own kernels.
A value the user has set is kept (some processors need a particular core type).
"""

from __future__ import annotations

import os
import sys

from trajopt import cpu

CORETYPE = "Haswell"
"""OpenBLAS's AVX2 + FMA kernels, which every x86-64 processor with AVX2 runs."""

_VARIABLES = ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS")


def pin() -> None:
    """Set ``OPENBLAS_CORETYPE`` (on a processor with AVX2 and FMA) and
    ``OPENBLAS_NUM_THREADS`` unless already set, and limit every BLAS loaded already to one
    thread."""
    if {"avx2", "fma"} <= cpu.features():
        os.environ.setdefault("OPENBLAS_CORETYPE", CORETYPE)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if "numpy" in sys.modules:  # its BLAS has chosen its kernels already; its threads can change
        from threadpoolctl import threadpool_limits
        threadpool_limits(limits=1, user_api="blas")


def state() -> dict:
    """What is in force: the two variables and each loaded BLAS with its kernels and threads
    (``pinned`` is False when a BLAS runs other kernels than the variable asks for, e.g.
    because numpy was imported before trajopt)."""
    from threadpoolctl import threadpool_info
    wanted = os.environ.get("OPENBLAS_CORETYPE")
    libraries = [{"library": os.path.basename(i["filepath"]), "version": i.get("version"),
                  "architecture": i.get("architecture"), "threads": i["num_threads"]}
                 for i in threadpool_info() if i.get("user_api") == "blas"]
    pinned = all(wanted is None or (lib["architecture"] or "").lower() == wanted.lower()
                 for lib in libraries)
    return {**{v: os.environ.get(v) for v in _VARIABLES}, "libraries": libraries,
            "pinned": pinned}
