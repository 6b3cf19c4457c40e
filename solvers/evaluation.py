"""Every problem call of a solver run, in one place: counted, charged against the budgets,
and offered to the archive of the best point (so no evaluated point is ever lost).

Violations are compared raw: a point with V = 1e-9 is infeasible here. The feasibility tolerance
only decides what a result *reports* as feasible, so it is never room to trade for objective.
"""

from __future__ import annotations

import time

import numpy as np

from problems.problem import Problem
from solvers.feasibility import best_index, better, violation


class BudgetExhausted(Exception):  # noqa: N818 (a stopping signal, not an error)
    """The next call would exceed the evaluation or the time budget."""

    def __init__(self, status: str) -> None:
        super().__init__(status)
        self.status = status


class Archive:
    """The best point evaluated so far by Deb's rules at ε = 0 (what a run returns), with its
    scaled constraint row (for the largest violation, ``maxcv``)."""

    def __init__(self) -> None:
        self.x: np.ndarray | None = None
        self.f, self.v, self.maxcv = np.inf, np.inf, np.inf

    def offer(self, X: np.ndarray, F: np.ndarray, V: np.ndarray, G: np.ndarray) -> bool:
        """Keep the best row of a batch if it beats the archived point; True if it did."""
        if len(X) == 0:
            return False
        i = best_index(F, V)
        if self.x is not None and not better(F[i], V[i], self.f, self.v):
            return False
        self.x, self.f, self.v = X[i].copy(), float(F[i]), float(V[i])
        self.maxcv = float(max(0.0, G[i].max())) if G.shape[1] else 0.0
        return True


class Evaluations:
    """Counted, budgeted, archived calls of ``problem``.

    Args:
        problem: the problem.
        scale: per-constraint divisors s_i of G (None: 1).
        max_evaluations: budget in evaluations (None: unlimited); a Jacobian row costs
            ``problem.jacobian_cost`` evaluations when exact, and the evaluations it makes by
            finite differences.
        max_time: budget in seconds from ``start`` (None: unlimited).
        start: ``time.perf_counter()`` at the start of the run.
        exact: use the problem's exact Jacobian when it has one (False: forward differences
            always).
    """

    def __init__(self, problem: Problem, scale: np.ndarray | None, max_evaluations: int | None,
                 max_time: float | None, start: float, exact: bool = True) -> None:
        self.problem, self.scale = problem, scale
        self.exact = exact and problem.has_jacobian
        self.max_evaluations, self.max_time, self.start = max_evaluations, max_time, start
        self.nfev, self.njev = 0, 0
        self.archive = Archive()

    @property
    def cost(self) -> float:
        """Evaluations charged so far: nfev + njev · jacobian_cost."""
        return self.nfev + self.njev * self.problem.jacobian_cost

    def remaining(self) -> float:
        """Evaluations left (inf without an evaluation budget)."""
        return np.inf if self.max_evaluations is None else self.max_evaluations - self.cost

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def _charge(self, cost: float) -> None:
        if cost > self.remaining():
            raise BudgetExhausted("max_evaluations")
        if self.max_time is not None and self.elapsed() >= self.max_time:
            raise BudgetExhausted("max_time")

    def evaluate(self, X: np.ndarray, charge: bool = True) -> tuple[np.ndarray, np.ndarray,
                                                                       np.ndarray]:
        """F (m,), V (m,) and the scaled G (m, k) of X (m, n); non-finite values become inf.
        Raises :class:`BudgetExhausted` instead of exceeding a budget (unless not ``charge``)."""
        if charge:
            self._charge(len(X))
        F, G = self.problem.evaluate(X)
        self.nfev += len(X)
        if self.scale is not None:
            G = G / self.scale
        V = violation(G)
        bad = ~np.isfinite(F) | ~np.isfinite(V)
        F, V = np.where(bad, np.inf, F), np.where(bad, np.inf, V)
        G = np.where(bad[:, None] | ~np.isfinite(G), np.inf, G)
        self.archive.offer(X, F, V, G)
        return F, V, G

    def jacobian(self, X: np.ndarray, F: np.ndarray, G: np.ndarray) -> tuple[np.ndarray,
                                                                             np.ndarray]:
        """∂F/∂x (m, n) and ∂G/∂x (m, k, n) of the scaled G at X, whose F and G are given:
        the problem's exact Jacobian when it has one (and ``exact``), else forward differences (step
        1.5e-8·max(1, |x_j|), backwards at the upper bound; n evaluations per point)."""
        m, n = X.shape
        if self.exact:
            self._charge(m * self.problem.jacobian_cost)
            dF, dG = self.problem.jacobian(X)
            self.njev += m
            if self.scale is not None:
                dG = dG / self.scale[:, None]
            return dF, dG
        h = 1.5e-8 * np.maximum(1.0, np.abs(X))
        h = np.where(X + h > self.problem.upper, -h, h)
        P = (X[:, None, :] + h[:, :, None] * np.eye(n)).reshape(m * n, n)
        Fp, _, Gp = self.evaluate(P)
        with np.errstate(invalid="ignore"):
            dF = (Fp.reshape(m, n) - F[:, None]) / h
            dG = (Gp.reshape(m, n, -1) - G[:, None, :]) / h[:, :, None]
        return dF, dG.transpose(0, 2, 1)
