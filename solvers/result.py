"""One result type for every solver, in the spirit of scipy's OptimizeResult."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Result:
    """The outcome of one solve.

    Attributes:
        x: best point found, shape (n_var,).
        f: its objective F.
        violation: its total scaled constraint violation V = Σ max(0, g_i/s_i) (0 when every
            constraint holds without slack).
        feasible: V ≤ the solver's feasibility tolerance.
        success: the solver ended normally and ``x`` meets the problem's success criteria: for
            a scenario ``metrics(x)["success"]`` (model §4; so a penalty formulation never
            claims an unreachable target), for other problems feasibility (see :func:`judge`).
        status: a short code: ``"max_iterations"``, ``"max_evaluations"``, ``"max_time"``,
            ``"target"``, ``"stall"``, ``"callback"``, ``"interrupted"``, or IPOPT's return status.
        message: one line for people.
        nit: iterations.
        nfev: problem evaluations (rows of X passed to ``evaluate``, or NLP function calls).
        wall_time: seconds.
        seed: the seed of the run (None for a deterministic solver).
        solver: the solver's name.
        history: per-iteration arrays (names depend on the solver: ``f``, ``violation``, ``w``,
            ``success_rate``, ``nfev`` for the PSO; ``f`` (the NLP objective) and ``inf_pr``
            (primal infeasibility) per IPOPT iteration of the best start for IPOPT).
        info: solver-specific extras (IPOPT statistics, the stages of a hybrid run).
        maxcv: its largest scaled violation max(0, max_i g_i/s_i), as scipy's ``maxcv`` (NaN
            where a solver does not report it).
        njev: exact Jacobian evaluations (rows), counted apart from ``nfev``.
    """

    x: np.ndarray
    f: float
    violation: float
    feasible: bool
    success: bool
    status: str
    message: str
    nit: int
    nfev: int
    wall_time: float
    seed: int | None
    solver: str
    history: dict[str, np.ndarray] = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    maxcv: float = math.nan
    njev: int = 0

    def __repr__(self) -> str:
        return (f"Result(solver={self.solver!r}, f={self.f:.6g}, violation={self.violation:.3g}, "
                f"success={self.success}, status={self.status!r}, nit={self.nit}, "
                f"nfev={self.nfev}, wall_time={self.wall_time:.2f})")


UNFINISHED = ("interrupted", "running")
"""Statuses of a run that did not end by itself (a result of it is never a success)."""


def judge(problem, x: np.ndarray, feasible: bool, ended: bool) -> bool:
    """A result's ``success``: the solver ended normally (``ended``) and x meets the problem's
    own criteria (``problem.succeeded(x)``), or is ``feasible`` when the problem has none."""
    if not ended:
        return False
    verdict = problem.succeeded(x)
    return bool(feasible if verdict is None else verdict)
