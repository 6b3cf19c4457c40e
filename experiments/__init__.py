"""Experiments: benchmarks and the reproduction of the paper's results."""

import trajopt  # noqa: F401 (first: it fixes the BLAS kernels before numpy loads)
