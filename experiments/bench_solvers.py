"""Solvers compared on the scenarios with one evaluation budget: ours and peer optimisers.

For each scenario and seed: ConstrainedPSO, Hybrid (the same PSO, then IPOPT), multistart IPOPT,
pyswarms' GlobalBestPSO on a penalty (F + 1e6·V), pymoo's PSO (constraints passed as inequality
constraints) and scipy's differential_evolution (with a vectorised NonlinearConstraint). Every
stochastic solver gets the same budget of problem evaluations; IPOPT's work is reported as its
NLP function calls. Success is the scenario's own (SPEC §4). Writes ``results/solvers.csv`` and
``.md``. The peers are an optional extra: ``pip install -e ".[peers]"``; a missing one is skipped.

    python -m experiments.bench_solvers [--scenarios dual_arm_reach,planar_reach] [--seeds 10]
        [--evaluations 12000]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

import problems
from experiments.report import write_table
from solvers import ConstrainedPSO, Hybrid, Ipopt
from solvers.feasibility import violation

PENALTY = 1e6


def ours(name: str, budget: int):
    pso = {"max_evaluations": budget, "max_iterations": 10**9}

    def pso_run(p, seed):
        r = ConstrainedPSO(**pso).solve(p, seed=seed)
        return r.x, r.nfev

    def hybrid_run(p, seed):
        r = Hybrid(pso=pso, ipopt={"max_iterations": 300}).solve(p, seed=seed)
        return r.x, r.nfev

    def ipopt_run(p, seed):
        r = Ipopt(multistart=3, max_iterations=300).solve(p, seed=seed)
        return r.x, r.nfev

    return {"ConstrainedPSO": pso_run, "Hybrid": hybrid_run, "Ipopt multistart 3": ipopt_run}


def peers(budget: int) -> dict:
    """The peer optimisers that are installed, each as (problem, seed) -> (x, nfev)."""
    found = {}
    try:
        import pyswarms

        def pyswarms_run(p, seed):
            np.random.seed(seed)  # noqa: NPY002 (pyswarms draws from the global generator)
            count = [0]

            def cost(X):
                F, G = p.evaluate(X)
                count[0] += len(X)
                return F + PENALTY * violation(G, tol=1e-6)

            opt = pyswarms.single.GlobalBestPSO(
                n_particles=40, dimensions=p.n_var, bounds=(p.lower, p.upper),
                options={"c1": 1.49445, "c2": 1.49445, "w": 0.7})
            _, x = opt.optimize(cost, iters=budget // 40 - 1, verbose=False)
            return x, count[0]

        found["pyswarms GlobalBestPSO (penalty)"] = pyswarms_run
    except ImportError:
        pass
    try:
        from pymoo.algorithms.soo.nonconvex.pso import PSO
        from pymoo.core.problem import Problem as MooProblem
        from pymoo.optimize import minimize

        def pymoo_run(p, seed):
            class Wrapped(MooProblem):
                def __init__(self):
                    super().__init__(n_var=p.n_var, n_obj=1, n_ieq_constr=p.n_con,
                                     xl=p.lower, xu=p.upper)

                def _evaluate(self, X, out, *args, **kwargs):
                    out["F"], out["G"] = p.evaluate(X)

            res = minimize(Wrapped(), PSO(pop_size=40), ("n_evals", budget), seed=seed,
                           verbose=False)
            x = res.X if res.X is not None else res.pop.get("X")[0]
            return np.atleast_2d(x)[0], int(res.algorithm.evaluator.n_eval)

        found["pymoo PSO"] = pymoo_run
    except ImportError:
        pass
    from scipy.optimize import NonlinearConstraint, differential_evolution

    def de_run(p, seed):
        """scipy asks for G and then F of the same points: each row is evaluated once."""
        count, memo = [0], {}

        def evaluate(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            X = np.atleast_2d(X.T)
            todo = [x for x in X if x.tobytes() not in memo]
            if todo:
                F, G = p.evaluate(np.array(todo))
                count[0] += len(todo)
                memo.update({x.tobytes(): (fv, gv) for x, fv, gv in zip(todo, F, G,
                                                                        strict=True)})
            return (np.array([memo[x.tobytes()][0] for x in X]),
                    np.array([memo[x.tobytes()][1] for x in X]))

        popsize = 15
        gens = max(budget // (popsize * p.n_var) - 1, 1)
        res = differential_evolution(lambda X: evaluate(X)[0],
                                     list(zip(p.lower, p.upper, strict=True)), seed=seed,
                                     constraints=NonlinearConstraint(lambda X: evaluate(X)[1].T,
                                                                     -np.inf, 0.0),
                                     vectorized=True, maxiter=gens, popsize=popsize,
                                     polish=False, updating="deferred", tol=0)
        return res.x, count[0]

    found["scipy differential_evolution"] = de_run
    return found


def main(argv: list[str] | None = None) -> pd.DataFrame:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", default="dual_arm_reach,planar_reach")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--evaluations", type=int, default=12_000)
    parser.add_argument("--out", type=Path, default=Path("results"))
    args = parser.parse_args(argv)
    names = args.scenarios.split(",")
    unknown = sorted(set(names) - set(problems.names()))
    if unknown:
        parser.error(f"unknown scenario(s) {unknown}; valid: {problems.names()}")
    if args.seeds < 1 or args.evaluations < 100:
        parser.error("--seeds must be >= 1 and --evaluations >= 100")
    rows = []
    for name in names:
        p = problems.get(name)
        for label, run in {**ours(name, args.evaluations), **peers(args.evaluations)}.items():
            for seed in range(args.seeds):
                start = time.perf_counter()
                x, nfev = run(p, seed)
                m = p.metrics(x, torques=False)
                rows.append({"scenario": name, "solver": label, "seed": seed,
                             "objective": m["objective"], "success": m["success"],
                             "violation": m["violation"], "nfev": nfev,
                             "wall_time": time.perf_counter() - start})
                print(rows[-1], flush=True)
    runs = pd.DataFrame(rows)
    table = runs.groupby(["scenario", "solver"], sort=False).agg(
        success_rate=("success", "mean"), median_objective=("objective", "median"),
        best_objective=("objective", "min"), median_nfev=("nfev", "median"),
        median_wall_time_s=("wall_time", "median")).reset_index()
    args.out.mkdir(parents=True, exist_ok=True)
    runs.to_csv(args.out / "solvers_runs.csv", index=False)
    write_table(table, args.out, "solvers",
                f"{args.seeds} seeds, {args.evaluations:,} evaluations for each stochastic "
                "solver; objective in SI units (Φ_int in rad²); success per SPEC §4.", ".4g")
    print(table.to_string(index=False))
    return table


if __name__ == "__main__":
    main()
