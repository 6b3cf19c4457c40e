"""Solvers: constrained PSO, IPOPT and the PSO → IPOPT hybrid, with one result type.

>>> import problems, solvers
>>> result = solvers.ConstrainedPSO(max_iterations=50).solve(problems.get("planar_reach"), seed=1)
"""

from solvers.hybrid import Hybrid
from solvers.ipopt import Ipopt
from solvers.pso import ConstrainedPSO
from solvers.result import Result

__all__ = ["ConstrainedPSO", "Hybrid", "Ipopt", "Result"]
