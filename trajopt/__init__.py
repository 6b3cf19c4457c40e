"""trajopt: free-floating space-robot trajectory planning (model, Bézier curves, rollout).

Importing it fixes the BLAS kernels and threads first (:mod:`trajopt.blas`), so that results are
the same bits on every x86-64 processor with AVX2.
"""

from trajopt import blas as _blas

_blas.pin()
