"""Gauss–Legendre nodes and Lagrange bases on [0, 1], in plain float arithmetic.

No LAPACK and no BLAS (numpy's ``leggauss`` takes eigenvalues): the same bits on every processor,
for the rollout's constants and for the reference that checks it.
"""

from __future__ import annotations

import math

import numpy as np


def gauss_legendre(s: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre nodes (increasing) and weights of s points on [0, 1], by Newton's method
    on the Legendre recurrence in plain float arithmetic (no LAPACK: the same bits on every
    processor)."""
    nodes, weights = [], []
    for i in range(s):
        x = math.cos(math.pi * (i + 0.75) / (s + 0.5))
        for _ in range(100):
            p0, p1 = 1.0, x
            for k in range(2, s + 1):
                p0, p1 = p1, ((2 * k - 1) * x * p1 - (k - 1) * p0) / k
            slope = s * (x * p1 - p0) / (x * x - 1)
            step = p1 / slope
            x -= step
            if abs(step) <= 1e-16:
                break
        nodes.append((1 - x) / 2)
        weights.append(1 / ((1 - x * x) * slope * slope))
    return np.array(nodes), np.array(weights)


def lagrange(nodes: np.ndarray, t: float) -> list[float]:
    """The Lagrange basis of ``nodes`` at t, in plain float arithmetic."""
    out = []
    for j, c in enumerate(nodes):
        v = 1.0
        for m, d in enumerate(nodes):
            if m != j:
                v *= (t - d) / (c - d)
        out.append(v)
    return out
