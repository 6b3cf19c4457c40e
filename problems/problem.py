"""The optimisation problem interface shared by every solver (model §8).

A problem is a box [lower, upper] of ``n_var`` variables, a batched objective F and ``n_con``
inequality constraints G, feasible where G ≤ 0. Solvers never look further than this, so a
trajectory scenario and a textbook benchmark are interchangeable. A problem may also have an NLP
view with exact derivatives (:meth:`Problem.nlp`, for IPOPT), a default guess and an execution
time; the base class says what a problem without them gives.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from dataclasses import field as dataclass_field

import casadi as ca
import numpy as np

from problems.derivatives import HessianParts
from trajopt.codegen import CASADI_LOCK


@dataclass(frozen=True)
class NLP:
    """The NLP view of a problem: minimise f(z) s.t. g(z) ≤ 0, lbz ≤ z ≤ ubz (CasADi MX).

    ``z`` is x, plus t_f as a last entry when the problem's time mode is ``"rule"`` and t_f
    matters (the NLP treats t_f as a variable with smooth limit conditions, model §3). ``f`` is
    the formulation's cost, scaled for the solver. ``p`` holds the problem's numbers (the
    task's, for a scenario) as parameters of f and g, with the values ``p_value``: NLPs that
    differ only in them share their compiled derivatives.
    """

    z: ca.MX
    f: ca.MX
    g: ca.MX
    lbz: np.ndarray
    ubz: np.ndarray
    n_var: int  # size of the problem's x
    p: ca.MX = dataclass_field(default_factory=lambda: ca.MX.sym("p", 0))
    p_value: np.ndarray = dataclass_field(default_factory=lambda: np.zeros(0))
    structure: str = ""
    """SHA-256 of the graphs that the NLP's derivatives and compiled code are made from (f
    and g of z and p, and what :attr:`derivatives` is built from): equal for NLPs that differ
    only in their numbers, so a solver can share what it built for one with the others
    without generating their code; "" for an NLP that does not say."""
    derive: Callable[[], tuple[dict[str, ca.Function], HessianParts] | None] | None = \
        dataclass_field(default=None, repr=False, compare=False)
    """Builds (:attr:`derivatives`, :attr:`hessian_parts`) when first asked for (the costly
    part of a scenario's NLP, which a solver shared by its :attr:`structure` never needs);
    None or returning None: CasADi's derivatives."""
    threads: int | None = None
    """Threads a solve may use (the problem's ``threads``; None: the machine's CPUs): IPOPT's
    derivatives run their parts on two where they may (:mod:`solvers.parallel_derivatives`)."""

    def _derived(self) -> tuple[dict[str, ca.Function], HessianParts] | None:
        with CASADI_LOCK:  # CasADi graphs, built under its lock as every other, once
            if not hasattr(self, "_built"):
                object.__setattr__(self, "_built", self.derive and self.derive())
            return self._built

    @property
    def derivatives(self) -> dict[str, ca.Function] | None:
        """Exact ``grad_f`` and ``jac_g``, and ``hess_lag`` (exact, or that of the terms of
        :attr:`hessian_parts`' ``model``), with the signatures of IPOPT's nlpsol, cheaper than
        CasADi's differentiation of f and g (:mod:`problems.derivatives`); None: CasADi's."""
        built = self._derived()
        return None if built is None else built[0]

    @property
    def hessian_parts(self) -> HessianParts | None:
        """The pieces of ``derivatives["hess_lag"]``, for compiling them side by side."""
        built = self._derived()
        return None if built is None else built[1]

    def to_z(self, x: np.ndarray, tf: float | None) -> np.ndarray:
        """NLP variables for a problem point x executed in tf seconds."""
        x = np.asarray(x, dtype=float)
        return np.append(x, tf) if self.z.numel() > self.n_var else x.copy()

    def from_z(self, z: np.ndarray) -> np.ndarray:
        """The problem point of NLP variables z."""
        return np.asarray(z, dtype=float).ravel()[: self.n_var].copy()


class Problem:
    """Base class: subclasses set ``name``, ``lower``, ``upper``, ``n_con`` and implement
    :meth:`_evaluate` on a validated batch."""

    name: str = "problem"
    lower: np.ndarray
    upper: np.ndarray
    n_con: int = 0

    @property
    def n_var(self) -> int:
        """Number of decision variables."""
        return int(self.lower.size)

    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Objective F (m,) and constraints G (m, n_con), feasible where G ≤ 0, for X (m, n_var).

        A single point of shape (n_var,) is accepted as a batch of one; an empty batch gives
        empty results.
        """
        X = self.check_batch(X, allow_empty=True)
        if len(X) == 0:
            return np.zeros(0), np.zeros((0, self.n_con))
        F, G = self._evaluate(X)
        return np.asarray(F, dtype=float).reshape(len(X)), \
            np.asarray(G, dtype=float).reshape(len(X), self.n_con)

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def compile(self, wait: bool = True) -> None:
        """Build what ``evaluate`` runs now (``wait=False``: in the background, where the
        problem can); nothing for a problem without compiled code."""

    def nlp(self) -> NLP:
        """The problem as an NLP with exact derivatives; ValueError for a problem without one."""
        raise ValueError(f"{self!r} has no NLP view with exact derivatives (nlp())")

    def default_guess(self) -> np.ndarray | None:
        """A problem-specific starting point (a scenario's straight line to the fixed-base IK of
        its goals), or None when the problem has none."""
        return None

    def execution_time(self, x: np.ndarray) -> float | None:
        """t_f of x (s) for a trajectory problem; None for others."""
        return None

    def succeeded(self, x: np.ndarray) -> bool | None:
        """Whether the point x meets this problem's own success criteria; None when it has none
        beyond G ≤ 0 (then a solver's feasibility decides). Scenarios use model §4."""
        return None

    has_jacobian: bool = False
    """Whether :meth:`jacobian` gives exact derivatives (solvers use finite differences
    otherwise)."""

    @property
    def jacobian_cost(self) -> float:
        """Evaluations a solver's budget charges for one exact Jacobian row (default n_var + 1,
        the price of forward differences; a problem with cheaper derivatives may say so)."""
        return float(self.n_var + 1)

    def jacobian(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """∂F/∂x (m, n_var) and ∂G/∂x (m, n_con, n_var) at X (m, n_var), if
        :attr:`has_jacobian`."""
        raise NotImplementedError(f"{self.name} has no exact Jacobian")

    def check_batch(self, X: np.ndarray, field: str = "X", allow_empty: bool = False,
                    in_box: bool = False) -> np.ndarray:
        """X as a float (m, n_var) array; ValueError naming ``field`` for a bad shape or value
        or, with ``in_box``, a value outside [lower, upper]."""
        X = as_floats(X, field)
        one = X.ndim == 1  # a point: its entries are named field[i], not field[row, i]
        if one:
            X = X[None, :]
        if X.ndim != 2 or X.shape[1] != self.n_var or (X.shape[0] == 0 and not allow_empty):
            minimum = 0 if allow_empty else 1
            raise ValueError(f"{field} must have shape (m, {self.n_var}) with m >= {minimum}, "
                             f"got {X.shape}")
        if not np.all(np.isfinite(X)):
            bad = np.argwhere(~np.isfinite(X))[0]
            raise ValueError(f"{field} must be finite, got {X[tuple(bad)]!r} at {tuple(bad)}")
        if in_box:
            outside = (X < self.lower) | (X > self.upper)
            if outside.any():
                r, i = (int(k) for k in np.argwhere(outside)[0])
                where = f"{field}[{i}]" if one else f"{field}[{r}, {i}]"
                raise ValueError(f"{where} = {float(X[r, i])!r} is outside the box "
                                 f"[{float(self.lower[i])!r}, {float(self.upper[i])!r}]")
        return X

    def check_point(self, x: np.ndarray, field: str = "x", in_box: bool = False) -> np.ndarray:
        """One point x as a float (n_var,) array (shape (n_var,) or (1, n_var)); ValueError
        naming ``field`` for more rows, a bad value or, with ``in_box``, a value outside
        [lower, upper]."""
        X = as_floats(x, field)
        if X.ndim == 2 and len(X) != 1:
            raise ValueError(f"{field} must be one point of shape ({self.n_var},), got {len(X)} "
                             f"rows (shape {X.shape})")
        return self.check_batch(X.reshape(-1) if X.ndim == 2 else X, field, in_box=in_box)[0]

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, n_var={self.n_var}, n_con={self.n_con})"


class FunctionProblem(Problem):
    """A problem from vectorised Python callables; see :func:`from_functions`."""

    def __init__(self, objective: Callable[[np.ndarray], np.ndarray],
                 constraints: Callable[[np.ndarray], np.ndarray] | None,
                 lower: np.ndarray, upper: np.ndarray, name: str = "function",
                 n_con: int | None = None,
                 jacobian: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
                 ) -> None:
        self.lower, self.upper = check_box(lower, upper)
        if jacobian is not None and not callable(jacobian):
            raise ValueError(f"jacobian must be callable or None, got {jacobian!r}")
        self._jacobian, self.has_jacobian = jacobian, jacobian is not None
        if not callable(objective):
            raise ValueError(f"objective must be callable, got {objective!r}")
        if constraints is not None and not callable(constraints):
            raise ValueError(f"constraints must be callable or None, got {constraints!r}")
        self.objective, self.constraints, self.name = objective, constraints, name
        if constraints is None:
            self.n_con = 0
        elif n_con is not None:
            self.n_con = int(n_con)
        else:
            probe = np.asarray(constraints(((self.lower + self.upper) / 2)[None, :]))
            if probe.ndim != 2 or probe.shape[0] != 1:
                raise ValueError(f"constraints must map (m, n) to (m, k), got shape "
                                 f"{probe.shape} for m = 1")
            self.n_con = probe.shape[1]

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        F = np.asarray(self.objective(X), dtype=float)
        if F.shape not in ((len(X),), (len(X), 1)):
            raise ValueError(f"objective must map (m, n) to (m,), got {F.shape} for m = {len(X)}")
        if self.constraints is None:
            return F, np.zeros((len(X), 0))
        G = np.asarray(self.constraints(X), dtype=float)
        if G.shape != (len(X), self.n_con):
            raise ValueError(f"constraints must map (m, n) to (m, {self.n_con}), got {G.shape}")
        return F, G

    def jacobian(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._jacobian is None:
            return super().jacobian(X)
        X = self.check_batch(X)
        dF, dG = (np.asarray(a, dtype=float) for a in self._jacobian(X))
        shapes = ((len(X), self.n_var), (len(X), self.n_con, self.n_var))
        if (dF.shape, dG.shape) != shapes:
            raise ValueError(f"jacobian must map (m, n) to arrays of shapes {shapes}, got "
                             f"{dF.shape} and {dG.shape}")
        return dF, dG


def as_floats(X, field: str) -> np.ndarray:
    """X as a float array; ValueError naming ``field`` for text, complex or ragged input."""
    if np.iscomplexobj(X):
        raise ValueError(f"{field} must be real, got a complex array")
    try:
        return np.asarray(X, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{field} must be an array of real numbers: {error}") from None


def check_box(lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validated float copies of box bounds: finite, 1-D, same length, lower < upper."""
    lo, hi = np.array(lower, dtype=float).ravel(), np.array(upper, dtype=float).ravel()
    if lo.size == 0 or lo.shape != hi.shape:
        raise ValueError(f"lower and upper must be non-empty and of one length, got {lo.shape} "
                         f"and {hi.shape}")
    for field, arr in (("lower", lo), ("upper", hi)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{field} must be finite, got {arr!r}")
    if not np.all(lo < hi):
        i = int(np.argmax(~(lo < hi)))
        raise ValueError(f"lower must be below upper, got lower[{i}] = {lo[i]!r}, "
                         f"upper[{i}] = {hi[i]!r}")
    return lo, hi


def from_functions(objective: Callable[[np.ndarray], np.ndarray],
                   constraints: Callable[[np.ndarray], np.ndarray] | None,
                   lower: np.ndarray, upper: np.ndarray, name: str = "function",
                   jacobian: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
                   ) -> Problem:
    """A :class:`Problem` from vectorised callables.

    Args:
        objective: maps X (m, n) to F (m,).
        constraints: maps X (m, n) to G (m, k), feasible where G ≤ 0; or None.
        lower: the box's lower bounds, shape (n,).
        upper: its upper bounds, shape (n,).
        name: a label for reports.
        jacobian: optional exact derivatives, X (m, n) → (∂F/∂x (m, n), ∂G/∂x (m, k, n)).
            Without it, solvers that use derivatives take forward differences (and charge their
            evaluations); with it, each Jacobian row is charged n + 1 evaluations.
    """
    return FunctionProblem(objective, constraints, lower, upper, name, jacobian=jacobian)
