"""The constrained PSO on benchmark problems with published optima (CEC 2006 and engineering).

Default options, 10 seeds per problem, at most 200,000 evaluations per run; a run succeeds when
it is feasible and f − f* ≤ 1e-4 · max(1, |f*|). Writes ``results/pso_benchmarks.csv`` and
``.md`` and prints the table.

    python -m experiments.bench_constrained [--seeds 10] [--evaluations 200000] [--jobs 2]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from experiments.report import write_table
from problems.benchmarks import BENCHMARKS
from solvers import ConstrainedPSO


def run(name: str, seed: int, evaluations: int) -> dict:
    bench = BENCHMARKS[name]
    r = ConstrainedPSO(max_iterations=10**9, max_evaluations=evaluations).solve(
        bench.problem(), seed=seed)
    return {"problem": name, "seed": seed, "f": r.f, "feasible": r.feasible,
            "solved": bench.solved(r.x), "nfev": r.nfev, "wall_time": r.wall_time}


def table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per problem: variables, f*, success rate, median and best f, median wall time."""
    rows = []
    for name, group in runs.groupby("problem", sort=False):
        bench = BENCHMARKS[name]
        rows.append({"problem": name, "n_var": len(bench.lower), "f_star": bench.f_star,
                     "success_rate": group["solved"].mean(),
                     "median_f": group["f"].median(), "best_f": group["f"].min(),
                     "feasible_rate": group["feasible"].mean(),
                     "median_wall_time_s": group["wall_time"].median()})
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> pd.DataFrame:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--evaluations", type=int, default=200_000)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("results"))
    args = parser.parse_args(argv)
    if min(args.seeds, args.evaluations, args.jobs) < 1:
        parser.error("--seeds, --evaluations and --jobs must be >= 1")
    jobs = [(name, seed, args.evaluations) for name in BENCHMARKS for seed in range(args.seeds)]
    with ProcessPoolExecutor(args.jobs) as pool:
        runs = pd.DataFrame(pool.map(run, *zip(*jobs, strict=True)))
    result = table(runs)
    write_table(result, args.out, "pso_benchmarks",
                f"Constrained PSO, default options, {args.seeds} seeds, at most "
                f"{args.evaluations:,} evaluations per run; success = feasible and "
                "f − f* ≤ 1e-4·max(1, |f*|).")
    print(result.to_string(index=False))
    print(f"problems at >= 80% success: {int(np.sum(result['success_rate'] >= 0.8))} of "
          f"{len(result)}")
    return result


if __name__ == "__main__":
    main()
