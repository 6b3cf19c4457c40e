"""The constrained PSO on the CEC 2006 suite g01–g24 with the competition's criterion, and what
each of its parts buys (ablation).

Every run: default options except the variant's, at most ``--evaluations`` evaluations
(derivative evaluations included), stopped at success: the CEC criterion — every G ≤ 0 without
slack (equalities |h| ≤ 1e-4), f − f* ≤ 1e-4 — checked on the returned point by
:meth:`problems.benchmarks.Benchmark.solved`. g20 (no known feasible point) is run and reported,
not counted. Writes ``results/<stem>_runs.csv`` (a row per run, as each ends),
``results/<stem>_benchmarks.{csv,md}`` (per problem and variant) and
``results/<stem>_summary.{csv,md}`` (per variant) and prints both. Peers (``--variants
cma_es,pygmo_gaco,...``) get the same functions, budget and seeds, and no early stop.

    python -m experiments.bench_constrained [--seeds 10] [--evaluations 500000] [--jobs 2]
        [--variants default,paper] [--ablation-seeds 3] [--stem pso] [--summarise]
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from experiments.report import (
    SPREAD,
    counts,
    gather_rows,
    quartiles,
    read_runs,
    spreads,
    write_table,
)
from problems.benchmarks import CEC2006, TOLERANCE, UNCOUNTED
from problems.problem import Problem
from solvers import TYPES, ConstrainedPSO

VARIANTS = {
    "default": {},
    "paper": {"preset": "paper"},
    "no_repair": {"repair": False},
    "no_local_search": {"local_search": False},
    "no_restarts": {"restarts": False},
    "no_epsilon": {"epsilon_control": 0.0},
}
"""Options of each row: the default swarm, the paper's (model §5), the default without one part."""

PEERS = {"cma_es": "cma_es", "pygmo_gaco": "pygmo_gaco", "scipy_de": "scipy_de",
         "pymoo_pso": "pymoo_pso", "pyswarms": "pyswarms"}
"""Peer rows: solver type names of :data:`solvers.TYPES`."""


class Timed(Problem):
    """A problem that adds up the wall time spent in its ``evaluate``."""

    def __init__(self, problem: Problem) -> None:
        self.inner, self.name, self.seconds = problem, problem.name, 0.0
        self.lower, self.upper, self.n_con = problem.lower, problem.upper, problem.n_con

    def evaluate(self, X):
        start = time.perf_counter()
        try:
            return self.inner.evaluate(X)
        finally:
            self.seconds += time.perf_counter() - start


def run(variant: str, name: str, seed: int, evaluations: int) -> dict:
    """One run; the swarm's overhead is the share of its wall time outside ``evaluate``."""
    bench = CEC2006[name]
    problem = Timed(bench.problem())
    if variant in PEERS:
        solver = TYPES[PEERS[variant]](max_evaluations=evaluations)
    else:
        solver = ConstrainedPSO(max_evaluations=evaluations, target=bench.f_star + TOLERANCE,
                                **VARIANTS[variant])
    r = solver.solve(problem, seed=seed)
    gap, maxcv = bench.error(r.x)
    return {"variant": variant, "problem": name, "seed": seed, "gap": gap, "maxcv": maxcv,
            "solved": bench.solved(r.x), "evaluations": r.nfev + r.njev * problem.jacobian_cost,
            "wall_time": r.wall_time, "overhead": 1 - problem.seconds / r.wall_time}


def per_problem(runs: pd.DataFrame) -> pd.DataFrame:
    """Per problem and variant: runs, successes, f − f* (median, 25 % and 75 % quantiles),
    median constraint violation, median evaluations to success, median overhead share."""
    rows = []
    for (variant, name), g in runs.groupby(["variant", "problem"], sort=False):
        ok = g[g["solved"]]
        gap, gap_q25, gap_q75 = quartiles(g["gap"])
        rows.append({"variant": variant, "problem": name, "counted": name not in UNCOUNTED,
                     "runs": len(g), "successes": int(g["solved"].sum()),
                     "success_rate": g["solved"].mean(), "median_gap": gap,
                     "gap_q25": gap_q25, "gap_q75": gap_q75,
                     "median_maxcv": g["maxcv"].median(),
                     "median_evaluations_to_success": ok["evaluations"].median()
                     if len(ok) else np.nan,
                     "median_overhead": g["overhead"].median()})
    return pd.DataFrame(rows)


def per_variant(runs: pd.DataFrame) -> pd.DataFrame:
    """Per variant, over the counted problems: runs, successes, problems always and never
    solved, evaluations to success (median, 25 % and 75 % quantiles), median overhead."""
    counted = runs[~runs["problem"].isin(UNCOUNTED)]
    rows = []
    for variant, g in counted.groupby("variant", sort=False):
        by_problem = g.groupby("problem")["solved"].mean()
        evaluations = quartiles(g.loc[g["solved"], "evaluations"])
        rows.append({"variant": variant, "runs": len(g), "seeds": g["seed"].nunique(),
                     "successes": int(g["solved"].sum()), "success_rate": g["solved"].mean(),
                     "problems_always_solved": int((by_problem == 1).sum()),
                     "problems_never_solved": ", ".join(by_problem.index[by_problem == 0]),
                     "median_evaluations_to_success": evaluations[0],
                     "evaluations_to_success_q25": evaluations[1],
                     "evaluations_to_success_q75": evaluations[2],
                     "median_overhead": g["overhead"].median()})
    return pd.DataFrame(rows)


def shown_problems(table: pd.DataFrame) -> pd.DataFrame:
    """:func:`per_problem` as its Markdown table shows it: successes of the runs ("9/10"),
    f − f* as median [25 %, 75 % quantiles]."""
    out = table.drop(columns=["runs", "successes", "success_rate", "median_gap", "gap_q25",
                              "gap_q75"])
    out.insert(3, "success", counts(table["successes"], table["runs"]))
    out.insert(4, f"f − f* {SPREAD}", spreads(table["median_gap"], table["gap_q25"],
                                                 table["gap_q75"]))
    return out


def shown_variants(summary: pd.DataFrame) -> pd.DataFrame:
    """:func:`per_variant` as its Markdown table shows it: successes of the runs, evaluations
    to success as median [25 %, 75 % quantiles]."""
    out = summary.drop(columns=["successes", "success_rate", "median_evaluations_to_success",
                                "evaluations_to_success_q25", "evaluations_to_success_q75"])
    out.insert(3, "success", counts(summary["successes"], summary["runs"]))
    out.insert(6, f"evaluations to success {SPREAD}", spreads(
        summary["median_evaluations_to_success"], summary["evaluations_to_success_q25"],
        summary["evaluations_to_success_q75"], ",.0f"))
    return out


def seeds_text(runs: pd.DataFrame) -> str:
    """How many seeds the rows of ``runs`` have: "10 seeds", or "10 seeds for the default
    swarm, 3 for the other rows"."""
    per_variant = runs.groupby("variant", sort=False)["seed"].nunique()
    others = per_variant.drop("default", errors="ignore")
    if "default" not in per_variant or others.empty or set(others) == {per_variant["default"]}:
        return f"{per_variant.max()} seeds"
    return (f"{per_variant['default']} seeds for the default swarm, {others.max()} for the "
            "other rows")


def write_tables(runs: pd.DataFrame, out: Path, stem: str,
                 evaluations: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    """:func:`per_problem` and :func:`per_variant` of ``runs`` (run at most ``evaluations``
    evaluations each) written as ``<out>/<stem>_benchmarks.{csv,md}`` and
    ``<out>/<stem>_summary.{csv,md}``; returned."""
    table, summary = per_problem(runs), per_variant(runs)
    budget = f"at most {evaluations:,} evaluations per run (derivatives included)"
    criterion = ("success: the returned point meets every g ≤ 0 without slack and every "
                 "|h| ≤ 1e-4, and f − f* ≤ 1e-4 (CEC 2006); runs stop at success")
    write_table(table, out, f"{stem}_benchmarks",
                f"CEC 2006, {budget}; {seeds_text(runs)}; {criterion} (peers: no early "
                "stop). g20 has no known feasible point (not counted). overhead = share of "
                "wall time outside evaluate.", floatfmt=".4g", shown=shown_problems(table))
    write_table(summary, out, f"{stem}_summary",
                f"CEC 2006 without g20, per solver or variant (each part of the default swarm "
                f"removed in turn), {budget}; {criterion}.", floatfmt=".4g",
                shown=shown_variants(summary))
    return table, summary


def main(argv: list[str] | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds of the default swarm")
    parser.add_argument("--ablation-seeds", type=int, default=3,
                        help="seeds of every other variant")
    parser.add_argument("--evaluations", type=int, default=None,
                        help="budget per run (default 500,000; with --summarise, required: "
                             "the budget the runs had)")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--problems", default=",".join(CEC2006))
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--stem", default="pso", help="file names: <stem>_benchmarks, ...")
    parser.add_argument("--summarise", action="store_true",
                        help="write the tables again from every row of <out>/<stem>_runs.csv, "
                             "running nothing")
    args = parser.parse_args(argv)
    if args.summarise and args.evaluations is None:
        parser.error("--summarise needs --evaluations: the budget of the runs in the file")
    evaluations = 500_000 if args.evaluations is None else args.evaluations
    variants, names = args.variants.split(","), args.problems.split(",")
    if min(args.seeds, args.ablation_seeds, evaluations, args.jobs) < 1:
        parser.error("--seeds, --ablation-seeds, --evaluations and --jobs must be >= 1")
    for v in variants:
        if v not in VARIANTS and v not in PEERS:
            parser.error(f"unknown variant {v!r}; valid: {list(VARIANTS) + list(PEERS)}")
    for n in names:
        if n not in CEC2006:
            parser.error(f"unknown problem {n!r}; valid: {list(CEC2006)}")
    path = args.out / f"{args.stem}_runs.csv"
    if not args.summarise:
        jobs = [(v, n, s, evaluations) for v in variants for n in names
                for s in range(args.seeds if v == "default" else args.ablation_seeds)]
        with ProcessPoolExecutor(args.jobs) as pool:
            gather_rows(pool.map(run, *zip(*jobs, strict=True), chunksize=4), path)
    # the tables come from the file in both cases, so that they are the same either way
    table, summary = write_tables(read_runs(path, parser), args.out, args.stem, evaluations)
    print(summary.to_string(index=False))
    print(table.to_string(index=False))
    return table, summary


if __name__ == "__main__":
    main()
