"""Derivative-based steps inside the swarm: Gauss–Newton repair of infeasible points and a local
SQP search (scipy's SLSQP) around the best point. Both go through
:class:`~solvers.evaluation.Evaluations`, so every call is charged and archived.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from solvers.evaluation import Archive, Evaluations
from solvers.feasibility import violation

MARGIN = 1e-10
"""Repair aims this far inside each violated or active constraint (scaled units), so that what
it returns is strictly feasible, not feasible up to round-off."""

REPAIR_STEPS = 30
"""Gauss–Newton trials that take the local search's start and last iterate onto the feasible
set."""

SCREENED_ROWS = 100
"""With more constraint rows than this, SLSQP sees the rows near activity one by one and the
far ones as one aggregate (:func:`aggregate`), as trajectory optimisers keep only the collision
pairs near contact: its subproblem's cost grows with its rows, and a scenario has hundreds of
clearance rows, most of them far from active. The aggregate is stricter than its rows (several
of them near 0 together make it positive), so a far row cannot become active within one
search; the next search, which screens again from its own start, can take it. With fewer rows
the subproblem is cheap next to the evaluations, and SLSQP sees every row."""

NEAR = 0.5
"""Rows of the scaled G above −NEAR at an SLSQP start are near activity (a clearance row's
unit is 5 cm: 2.5 cm of clearance); the others enter as one aggregate, which stays inactive
while they are all below −NEAR/2. The band is narrow because each row SLSQP linearises is one
more that can make its subproblem incompatible and costlier: with 15 cm, the search on
``dual_arm_reactionless`` linearised 258 of its 992 rows and ended outside the feasible set
in half the seeds."""


def aggregate(g: np.ndarray, margin: float) -> tuple[float, np.ndarray]:
    """One row for the rows g (k,): A = Σ max(0, g + margin)² − margin², and ∂A/∂g (k,).

    A ≤ 0 only if every row is ≤ 0 (a row above 0 alone makes A positive), but not conversely
    (several rows near 0 together make A positive); A = −margin² while every row is at or
    below −margin, and A is continuously differentiable. It takes arithmetic alone,
    so its bits are the same on every processor (numpy's exp would not be: :mod:`trajopt.libm`).
    A non-finite row gives (inf, 0)."""
    if not np.all(np.isfinite(g)):
        return np.inf, np.zeros_like(g)
    excess = np.maximum(g + margin, 0.0)
    return float(excess @ excess - margin * margin), 2 * excess


def repair_step(G: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Δx = −J_v⁺ (G_v + margin) on the violated rows v of G (k,), J (k, n), and on the rows
    already at the margin (so the step does not push them out): the least-norm Gauss–Newton
    step onto those constraints (Takahama and Sakai's gradient-based mutation)."""
    v = G > -2 * MARGIN
    if not (G > 0).any() or not np.all(np.isfinite(J[v])):
        return np.zeros(J.shape[1])
    return -np.linalg.pinv(J[v]) @ (G[v] + MARGIN)


def repair(ev: Evaluations, X: np.ndarray, F: np.ndarray, V: np.ndarray, G: np.ndarray,
           steps: int, lower: np.ndarray, upper: np.ndarray):
    """Up to ``steps`` trials of a Gauss–Newton step for each infeasible row of X; a trial is
    kept only if it lowers the violation V, otherwise the next trial from that point is half as
    long. Returns X, F, V, G updated (copies)."""
    X, F, V, G = X.copy(), F.copy(), V.copy(), G.copy()
    active = np.flatnonzero((V > 0) & np.isfinite(V))
    length = np.ones(len(X))
    for _ in range(steps):
        if active.size == 0:
            break
        _, dG = ev.jacobian(X[active], F[active], G[active])
        step = np.array([repair_step(G[i], dG[j]) for j, i in enumerate(active)])
        trial = np.clip(X[active] + length[active, None] * step, lower, upper)
        Ft, Vt, Gt = ev.evaluate(trial)
        keep = Vt < V[active]
        idx = active[keep]
        X[idx], F[idx], V[idx], G[idx] = trial[keep], Ft[keep], Vt[keep], Gt[keep]
        length[active[~keep]] /= 2
        active = active[V[active] > 0]
    return X, F, V, G


def polish(ev: Evaluations, x0: np.ndarray, lower: np.ndarray, upper: np.ndarray,
           max_iterations: int) -> Archive:
    """SLSQP on min F s.t. G ≤ 0 inside the box (far rows aggregated: :data:`SCREENED_ROWS`),
    with the Jacobians of :meth:`Evaluations.jacobian`, from x0 (first :func:`repair`-ed if it
    is infeasible), then :func:`repair` of its last iterate if that is infeasible. If no point
    this search has evaluated is feasible, SLSQP once more from the best of them on the
    constraints alone (zero objective), then the same repair: on ``dual_arm_reactionless`` the
    non-smooth t_f of the time rule keeps the first search outside the feasible set. Returns
    the best point it evaluated by Deb's rules (every point also goes to the run's archive). A
    :class:`~solvers.evaluation.BudgetExhausted` propagates."""
    cache: dict[bytes, tuple] = {}
    best = Archive()

    def values(x: np.ndarray) -> tuple:
        x = np.clip(x, lower, upper)
        key = x.tobytes()
        if key not in cache:
            F, V, G = ev.evaluate(x[None, :])
            best.offer(x[None, :], F, V, G)
            cache[key] = [x, F, G, None]
        return cache[key]

    def derivatives(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        entry = values(x)
        if entry[3] is None:
            dF, dG = ev.jacobian(entry[0][None, :], entry[1], entry[2])
            entry[3] = (np.nan_to_num(dF[0]), np.nan_to_num(dG[0]))
        return entry[3]

    def fun(x):
        f = values(x)[1][0]
        return f if np.isfinite(f) else 1e300

    def slsqp_rows(g: np.ndarray) -> np.ndarray:
        """Rows g ≤ 0 as SLSQP's −g ≥ 0, a non-finite row as violated."""
        return np.nan_to_num(-g, nan=-1e300, neginf=-1e300)

    def con(x):  # with a margin, SLSQP's linearised rows are often incompatible on scenarios
        return slsqp_rows(values(x)[2][0])

    def rows_from(start: np.ndarray) -> list[dict]:
        """SLSQP's constraints for a search from ``start``: every row, or (above
        SCREENED_ROWS rows, at least two of them far at ``start``) those near activity at
        ``start`` and the aggregate of the others."""
        if ev.problem.n_con == 0:
            return []
        every = [{"type": "ineq", "fun": con, "jac": lambda x: -derivatives(x)[1]}]
        if ev.problem.n_con <= SCREENED_ROWS:
            return every
        # Evaluations makes a row with a non-finite entry +inf throughout: near, never far
        far = values(start)[2][0] <= -NEAR
        if np.count_nonzero(far) < 2:
            return every
        near = ~far

        def screened(x):
            g = values(x)[2][0]
            return slsqp_rows(np.append(g[near], aggregate(g[far], NEAR / 2)[0]))

        def screened_jacobian(x):
            dG = derivatives(x)[1]
            weights = aggregate(values(x)[2][0][far], NEAR / 2)[1]
            return -np.vstack([dG[near], np.nan_to_num(weights @ dG[far])])

        return [{"type": "ineq", "fun": screened, "jac": screened_jacobian}]

    def onto_feasible(x: np.ndarray) -> None:
        """x (clipped to the box) evaluated and, if infeasible, repaired."""
        x, F, G, _ = values(x)
        V = violation(G)
        if V[0] > 0:
            best.offer(*repair(ev, x[None, :], F, V, G, REPAIR_STEPS, lower, upper))

    def sqp(start: np.ndarray, objective, gradient) -> None:
        """SLSQP from ``start``, then its last iterate onto the feasible set: SLSQP's iterates
        approach it from outside (a failed SLSQP keeps what it evaluated)."""
        try:
            end = minimize(objective, start, jac=gradient,
                           bounds=list(zip(lower, upper, strict=True)),
                           constraints=rows_from(start), method="SLSQP",
                           options={"maxiter": max_iterations, "ftol": 1e-12}).x
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            return
        onto_feasible(end)

    onto_feasible(x0)
    sqp(best.x, fun, lambda x: derivatives(x)[0])
    if best.v > 0:
        sqp(best.x, lambda x: 0.0, np.zeros_like)
    return best
