"""What every solver is: ``solve(problem, *, x0=None, seed=None) -> Result``.

Ours (:class:`~solvers.pso.ConstrainedPSO`, :class:`~solvers.ipopt.Ipopt`,
:class:`~solvers.hybrid.Hybrid`) and the peers (:mod:`solvers.peers`) all follow it, so that a
script, a test or the experiment runner can swap one for another.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from problems.problem import Problem
from solvers.result import Result


@runtime_checkable
class Solver(Protocol):
    """A minimiser of a :class:`~problems.problem.Problem`.

    ``name`` is the short name that results carry. ``solve`` minimises ``problem`` from ``x0``
    (a point of the box, shape (n_var,); a population-based solver also takes rows, shape
    (k, n_var), as the first k members of its population; None: the solver's own start) with
    the random stream of ``seed`` (None: a fresh one, reported in the result), and returns a
    :class:`~solvers.result.Result`. A deterministic solver ignores ``seed``.
    """

    name: str

    def solve(self, problem: Problem, *, x0: np.ndarray | None = None,
              seed: int | None = None) -> Result:
        """Minimise ``problem``; see the class."""
        ...
