"""Any constrained problem from vectorised Python functions: CEC 2006's g06, whose optimum is
published (f* = −6961.81387558015 at x* = (14.095, 0.84296)).

    python examples/from_functions.py
"""

import numpy as np

import trajopt


def objective(X: np.ndarray) -> np.ndarray:        # X (m, 2) -> F (m,)
    return (X[:, 0] - 10) ** 3 + (X[:, 1] - 20) ** 3


def constraints(X: np.ndarray) -> np.ndarray:      # X (m, 2) -> G (m, 2), feasible where G <= 0
    return np.column_stack([-(X[:, 0] - 5) ** 2 - (X[:, 1] - 5) ** 2 + 100,
                            (X[:, 0] - 6) ** 2 + (X[:, 1] - 5) ** 2 - 82.81])


p = trajopt.from_functions(objective, constraints, [13.0, 0.0], [100.0, 100.0], name="g06")
r = trajopt.ConstrainedPSO(max_evaluations=20_000).solve(p, seed=1)
print(f"{r.message}: f = {r.f:.6f} (f* = -6961.813876), x = {r.x.round(5)}, maxcv {r.maxcv:.1e}")
