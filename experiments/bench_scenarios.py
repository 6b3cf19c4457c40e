"""The constrained swarm on the trajectory scenarios at an equal evaluation budget, and what each
of its parts buys there (ablation).

Every run: default options except the variant's, at most ``--evaluations`` evaluations
(derivatives charged: n_var per Jacobian by differences, n_var + 1 per exact row). Success is
model §4's (:meth:`~problems.scenario.ScenarioProblem.succeeded`). Writes
``results/<stem>_runs.csv`` (one row per run) and ``results/<stem>_summary.{csv,md}`` (per
scenario and variant: successes, median Φ_int in deg², the objective's median and quartiles,
median wall time) and prints the summary. The issue 9 target: the default swarm, 10 seeds,
50,000 evaluations, ≥ 9 of 10 successes on each of the four scenarios and median Φ_int ≤ 1 deg²
on ``dual_arm_reach``.

    python -m experiments.bench_scenarios [--seeds 10] [--evaluations 50000] [--jobs 1]
        [--variants default,exact_jacobian,paper] [--scenarios dual_arm_reach,...] [--summarise]
"""

from __future__ import annotations

import argparse
import math
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pandas as pd

import problems
from experiments import bench_constrained
from experiments.report import (
    SPREAD,
    counts,
    gather_rows,
    quartiles,
    read_runs,
    spreads,
    write_table,
)
from experiments.runs import problem_of
from experiments.tables import OBJECTIVE_UNITS
from solvers import ConstrainedPSO

SCENARIOS = ("dual_arm_reach", "dual_arm_reactionless", "dual_arm_capture", "single_arm_reach")

VARIANTS = {**bench_constrained.VARIANTS, "exact_jacobian": {"exact_jacobian": True},
            "no_initial_guess": {"initial_guess": False}}
"""Options of each row: those of the CEC 2006 ablation (the default swarm, the paper's, the
default without one part), the default with the exact Jacobian instead of differences, and
without the default guess in its initial swarm."""


def run(variant: str, name: str, seed: int, evaluations: int, threads: int) -> dict:
    """One run (evaluations on ``threads`` threads) and the model §4 metrics of its returned
    point."""
    p = problem_of(name, {}, threads)  # built once per process
    r = ConstrainedPSO(max_evaluations=evaluations, **VARIANTS[variant]).solve(p, seed=seed)
    m = p.metrics(r.x, torques=False)
    return {"variant": variant, "scenario": name, "seed": seed, "success": m["success"],
            "objective": m["objective"], "phi_int_deg2": m["phi_int"] / math.radians(1) ** 2,
            "e_p_mm": m["e_p"] * 1e3, "e_o_deg": math.degrees(m.get("e_o", math.nan)),
            "violation": m["violation"], "nfev": r.nfev, "njev": r.njev,
            "evaluations": r.nfev + r.njev * p.jacobian_cost, "wall_time": r.wall_time}


def summary(runs: pd.DataFrame) -> pd.DataFrame:
    """Per scenario and variant: runs, successes, medians of Φ_int, violation and wall time,
    and the objective (Φ_int in deg², or t_f in s) as median with its 25 % and 75 % quantiles."""
    rows = []
    for (name, variant), g in runs.groupby(["scenario", "variant"], sort=False):
        unit, factor = OBJECTIVE_UNITS[problems.SCENARIOS[name].objective]
        median, q25, q75 = quartiles(g["objective"] * factor)
        rows.append({"scenario": name, "variant": variant, "runs": len(g),
                     "successes": int(g["success"].sum()),
                     "median_phi_int_deg2": g["phi_int_deg2"].median(), "objective_unit": unit,
                     "objective_median": median, "objective_q25": q25, "objective_q75": q75,
                     "median_violation": g["violation"].median(),
                     "median_wall_time_s": g["wall_time"].median()})
    return pd.DataFrame(rows)


def shown(table: pd.DataFrame) -> pd.DataFrame:
    """The summary as its Markdown table shows it: successes of the runs ("9/10"), the
    objective as median [25 %, 75 % quantiles]."""
    out = table.drop(columns=["runs", "successes", "objective_median", "objective_q25",
                              "objective_q75"])
    out.insert(2, "success", counts(table["successes"], table["runs"]))
    out.insert(5, f"objective {SPREAD}", spreads(table["objective_median"],
                                                  table["objective_q25"],
                                                  table["objective_q75"]))
    return out


def write_summary(runs: pd.DataFrame, out: Path, stem: str, evaluations: int) -> pd.DataFrame:
    """:func:`summary` of ``runs`` (run at most ``evaluations`` evaluations each) written as
    ``<out>/<stem>_summary.{csv,md}``; returned."""
    table = summary(runs)
    write_table(table, out, f"{stem}_summary",
                f"The constrained swarm on the scenarios, {runs['seed'].nunique()} seeds, at most "
                f"{evaluations:,} evaluations per run (derivatives included: n_var per Jacobian "
                "by differences, n_var + 1 per exact row); success: model §4 (e_p ≤ 5 mm, "
                "e_o ≤ 0.5° on every arm, every constraint met).", floatfmt=".4g",
                shown=shown(table))
    return table


def main(argv: list[str] | None = None) -> pd.DataFrame:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--evaluations", type=int, default=None,
                        help="budget per run (default 50,000; with --summarise, required: the "
                             "budget the runs had)")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--variants", default="default")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--stem", default="scenario_swarm")
    parser.add_argument("--summarise", action="store_true",
                        help="write the summary again from every row of <out>/<stem>_runs.csv, "
                             "running nothing")
    args = parser.parse_args(argv)
    if args.summarise and args.evaluations is None:
        parser.error("--summarise needs --evaluations: the budget of the runs in the file")
    evaluations = 50_000 if args.evaluations is None else args.evaluations
    variants, names = args.variants.split(","), args.scenarios.split(",")
    if min(args.seeds, evaluations, args.jobs) < 1:
        parser.error("--seeds, --evaluations and --jobs must be >= 1")
    for v in variants:
        if v not in VARIANTS:
            parser.error(f"unknown variant {v!r}; valid: {list(VARIANTS)}")
    for n in names:
        if n not in problems.names():
            parser.error(f"unknown scenario {n!r}; valid: {problems.names()}")
    path = args.out / f"{args.stem}_runs.csv"
    if not args.summarise:
        threads = max(1, (os.cpu_count() or 1) // args.jobs)  # no oversubscription
        jobs = [(v, n, s, evaluations, threads) for s in range(args.seeds) for n in names
                for v in variants]  # seed by seed, so that a run cut short has every row
        with ProcessPoolExecutor(args.jobs) as pool:
            gather_rows(pool.map(run, *zip(*jobs, strict=True)), path)
    # the summary comes from the file in both cases, so that it is the same either way
    table = write_summary(read_runs(path, parser), args.out, args.stem, evaluations)
    print(table.to_string(index=False))
    return table


if __name__ == "__main__":
    main()
