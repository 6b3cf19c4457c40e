"""Solvers: constrained PSO, IPOPT and the PSO → IPOPT hybrid, and peers, behind one contract
(:class:`Solver`) with one result type.

>>> import problems, solvers
>>> result = solvers.ConstrainedPSO(max_iterations=50).solve(problems.get("planar_reach"), seed=1)
"""

import trajopt  # noqa: F401 (first: it fixes the BLAS kernels before numpy loads)

# isort: split
from solvers.base import Solver
from solvers.hybrid import Hybrid
from solvers.ipopt import Ipopt
from solvers.peers import CMAES, DifferentialEvolution, PygmoGACO, PymooPSO, PyswarmsPSO
from solvers.pso import ConstrainedPSO
from solvers.result import Result

TYPES = {"ConstrainedPSO": ConstrainedPSO, "Ipopt": Ipopt, "Hybrid": Hybrid,
         "pyswarms": PyswarmsPSO, "pymoo_pso": PymooPSO, "scipy_de": DifferentialEvolution,
         "cma_es": CMAES, "pygmo_gaco": PygmoGACO}
"""Solver classes by the type name that experiment configs use."""


def make(kind: str, **options):
    """The solver of type ``kind`` (a key of :data:`TYPES`) with ``options``."""
    if kind not in TYPES:
        raise ValueError(f"unknown solver type {kind!r}; valid types: {list(TYPES)}")
    return TYPES[kind](**options)


__all__ = ["CMAES", "TYPES", "ConstrainedPSO", "DifferentialEvolution", "Hybrid", "Ipopt",
           "PygmoGACO", "PymooPSO", "PyswarmsPSO", "Result", "Solver", "make"]
