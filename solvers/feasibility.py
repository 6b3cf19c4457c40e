"""Constraint violation and Deb's feasibility rules: the one place where "better" is decided."""

from __future__ import annotations

import numpy as np


def violation(G: np.ndarray, scale: np.ndarray | None = None, tol: float = 0.0) -> np.ndarray:
    """V = Σ_i max(0, g_i / s_i) per row of G (m, k); values ≤ ``tol`` count as 0 (feasible)."""
    G = np.asarray(G, dtype=float)
    if G.shape[-1] == 0:
        return np.zeros(G.shape[:-1])
    scaled = G if scale is None else G / scale
    v = np.maximum(scaled, 0.0).sum(axis=-1)
    return np.where(v <= tol, 0.0, v)


def better(f_a: np.ndarray, v_a: np.ndarray, f_b: np.ndarray, v_b: np.ndarray,
           eps: float = 0.0) -> np.ndarray:
    """Where a is strictly better than b by Deb's rules, at an ε-level (elementwise).

    Points with V ≤ ε count as feasible. Both feasible (or equally infeasible): lower objective;
    otherwise lower V. With ε = 0 these are exactly Deb's rules: feasible beats infeasible, two
    feasible compare by objective, two infeasible by violation (Takahama and Sakai's ε-constrained
    comparison generalises them).
    """
    f_a, v_a, f_b, v_b = (np.asarray(a, dtype=float) for a in (f_a, v_a, f_b, v_b))
    by_objective = ((v_a <= eps) & (v_b <= eps)) | (v_a == v_b)
    return np.where(by_objective, f_a < f_b, v_a < v_b)


def best_index(f: np.ndarray, v: np.ndarray, eps: float = 0.0) -> int:
    """Index of the best entry under :func:`better` at level ε (the first one on ties)."""
    f, v = np.asarray(f, dtype=float), np.asarray(v, dtype=float)
    feasible = np.flatnonzero(v <= eps)
    if feasible.size:
        return int(feasible[np.argmin(f[feasible])])
    return int(np.argmin(v))


def worst_index(f: np.ndarray, v: np.ndarray, eps: float = 0.0) -> int:
    """Index of the worst entry under :func:`better` at level ε."""
    f, v = np.asarray(f, dtype=float), np.asarray(v, dtype=float)
    infeasible = np.flatnonzero(v > eps)
    if infeasible.size:
        return int(infeasible[np.argmax(v[infeasible])])
    return int(np.argmax(f))
