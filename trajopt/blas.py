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

It replaces a value of ``OPENBLAS_CORETYPE`` that was set already (which is how another
processor's choice is simulated, and :func:`state` records it); ``TRAJOPT_BLAS=native`` leaves
OpenBLAS its own choice. The generic SSE3 kernels (``Prescott``), which every x86-64 processor
runs, made IPOPT and the swarm three times slower on ``dual_arm_reach``; a processor without
AVX2 keeps its own kernels.
"""

from __future__ import annotations

import os
import sys
import warnings

from trajopt import cpu

CORETYPE = "Haswell"
"""OpenBLAS's AVX2 + FMA kernels, which every x86-64 processor with AVX2 runs."""

_VARIABLES = ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS", "TRAJOPT_BLAS")
_REPLACED: dict[str, str] = {}  # values that pin() replaced


def pin() -> None:
    """Set ``OPENBLAS_CORETYPE`` to :data:`CORETYPE` (on a processor with AVX2 and FMA, unless
    ``TRAJOPT_BLAS=native``) and ``OPENBLAS_NUM_THREADS`` to 1 unless set, and limit every BLAS
    loaded already to one thread."""
    native = os.environ.get("TRAJOPT_BLAS", "").lower() == "native"
    if not native and {"avx2", "fma"} <= cpu.features():
        if os.environ.get("OPENBLAS_CORETYPE", CORETYPE) != CORETYPE:
            _REPLACED.setdefault("OPENBLAS_CORETYPE", os.environ["OPENBLAS_CORETYPE"])
        os.environ["OPENBLAS_CORETYPE"] = CORETYPE
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if "numpy" in sys.modules:  # its BLAS has chosen its kernels already; its threads can change
        from threadpoolctl import threadpool_limits
        threadpool_limits(limits=1, user_api="blas")
        if not state()["pinned"]:
            warnings.warn("numpy was imported before trajopt, and its OpenBLAS runs other "
                          f"kernels than {os.environ.get('OPENBLAS_CORETYPE')}: results may "
                          "differ in the last bits from those of `trajopt run` and of other "
                          "machines; import trajopt first", RuntimeWarning, stacklevel=3)


def state() -> dict:
    """What is in force: the variables, the values :func:`pin` replaced, and each loaded BLAS
    with its kernels and threads (``pinned`` is False when a BLAS runs other kernels than the
    variable asks for, e.g. because numpy was imported before trajopt)."""
    from threadpoolctl import threadpool_info
    wanted = os.environ.get("OPENBLAS_CORETYPE")
    libraries = [{"library": os.path.basename(i["filepath"]), "version": i.get("version"),
                  "architecture": i.get("architecture"), "threads": i["num_threads"]}
                 for i in threadpool_info() if i.get("user_api") == "blas"]
    pinned = all(wanted is None or (lib["architecture"] or "").lower() == wanted.lower()
                 for lib in libraries)
    return {**{v: os.environ.get(v) for v in _VARIABLES}, "replaced": dict(_REPLACED),
            "libraries": libraries, "pinned": pinned}
