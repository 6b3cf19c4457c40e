"""The global optimum of ``planar_reach``, found once by a dense grid with local polish.

Every point of a 21⁴ grid over the box of the four decision variables is evaluated; the 200 best
by Deb's rules and the 200 best by a penalty merit (objective + 1e3 · violation) start IPOPT; the
best feasible polished point is the optimum. Writes ``results/planar_reach_optimum.json``, which
the tests read.

    python -m experiments.planar_optimum [--points 21] [--starts 200]
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np

import problems
from solvers import Ipopt
from solvers.feasibility import better, violation

OUT = Path("results") / "planar_reach_optimum.json"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=21, help="grid points per variable")
    parser.add_argument("--starts", type=int, default=200, help="polish starts per ranking")
    args = parser.parse_args(argv)
    p = problems.get("planar_reach")
    axes = [np.linspace(lo, hi, args.points) for lo, hi in zip(p.lower, p.upper, strict=True)]
    grid = np.array(list(itertools.product(*axes)))
    F, G = p.evaluate(grid)
    V = violation(G, tol=1e-6)
    by_rules = np.lexsort((F, V))[: args.starts]
    by_merit = np.argsort(F + 1e3 * V, kind="stable")[: args.starts]  # ties by index: numpy
    # sorts with processor-specific code whose order of equal keys differs
    starts = grid[np.unique(np.concatenate([by_rules, by_merit]))]
    ipopt = Ipopt(hessian="exact", max_iterations=300)  # the Hessian the reference was made with
    best = None
    for x0 in starts:
        r = ipopt.solve(p, x0=x0)
        if r.feasible and (best is None or better(r.f, r.violation, best.f, best.violation)):
            best = r
    if best is None:
        raise SystemExit("no polished point is feasible")
    metrics = p.metrics(best.x, torques=False)
    record = {"scenario": "planar_reach", "x": best.x.tolist(), "f": best.f,
              "phi_int_rad2": metrics["phi_int"], "e_p_m": metrics["e_p"],
              "success": metrics["success"], "grid_points": int(len(grid)),
              "polish_starts": int(len(starts)), "method": __doc__.splitlines()[0]}
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps(record, indent=2))
    return record


if __name__ == "__main__":
    main()
