"""IPOPT's ``"modified"`` Hessian: the exact Lagrangian Hessian with its eigenvalues replaced by
their absolute values (Greenstadt 1967; the "saddle-free" Newton step of Dauphin et al. 2014).

Where the Hessian is indefinite, IPOPT adds δ·I to it, trying larger δ until the factorised
KKT matrix has the right inertia, and shifts every direction by the same δ. The modified matrix
is positive definite: IPOPT factorises it once per iteration, the directions of negative
curvature change sign, and those of positive curvature keep their length unless their
curvature is below the floor (:data:`FLOOR`), which is raised to it. Where every eigenvalue of
the Hessian is above the floor, it is the exact one. The eigendecomposition is
:mod:`trajopt.symmetric`'s, the same bits on every x86-64.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from solvers.nlp_callback import NLPCallback
from trajopt import symmetric

FLOOR = 1e-8
"""Least eigenvalue, relative to max(1, the largest |eigenvalue|): the Hessian is singular
along a valley of optima (dual_arm_reach, where Φ_int ≈ 0 on a manifold of arm motions)."""


class ModifiedHessian(NLPCallback):
    """``hessian`` ((x, p, σ, λ) → the upper triangle of ∇²L, as IPOPT's ``hess_lag``)
    modified by :func:`trajopt.symmetric.absolute`; its output is dense (the modification
    fills in any structural zero)."""

    def __init__(self, name: str, hessian: ca.Function, floor: float = FLOOR) -> None:
        self.hessian, self.floor = hessian, floor
        self.n = hessian.size1_out(0)
        if not hessian.sparsity_out(0).is_triu():
            raise ValueError(f"{hessian.name()} must return an upper triangle")
        self.upper = ca.Sparsity.upper(self.n)
        NLPCallback.__init__(self, name, hessian, [self.upper])

    def eval(self, args: list) -> list:
        upper = np.array(ca.densify(self.hessian.call(args)[0]))
        # absolute reads a lower triangle: the transpose of the upper one is the whole of ∇²L
        return [ca.project(ca.DM(symmetric.absolute(upper.T, self.floor)), self.upper)]
