"""One comparison table of every solver on the scenarios and on CEC 2006, from result files.

Reads the summary table of a sweep (``trajopt run peers``: per scenario × solver) and the
per-variant summaries of :mod:`experiments.bench_constrained` runs (CEC 2006, one or more files),
and writes ``<out>/comparison.{csv,md}``: one row per solver; per scenario its SPEC §4 success
(%), median and best (successful) objective, median evaluations and median wall time; on CEC 2006
its success (%) and the problems it never solved. A solver with no row in one source has empty
cells there (IPOPT and the Hybrid need an NLP view with exact derivatives, which the CEC functions
do not have).

    python -m experiments.comparison [--sweep results/peers/tables/summary.csv]
        [--cec results/cec_comparison_summary.csv ...] [--out results]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from experiments.report import write_table

CEC_NAMES = {"default": "ConstrainedPSO", "paper": "ConstrainedPSO-paper"}
"""Sweep labels of the :mod:`experiments.bench_constrained` variants whose names differ (the peers
carry their solver type name in both)."""


def comparison(sweep: pd.DataFrame, cec: pd.DataFrame) -> pd.DataFrame:
    """One row per solver (in the sweep's order, then CEC-only ones): scenario columns
    ``<scenario> success (%)``, ``… median (unit)``, ``… best (unit)``, ``… evaluations``,
    ``… wall time (s)``, then ``CEC success (%)``, ``CEC runs`` and ``CEC never solved``."""
    table = pd.DataFrame({"solver": list(dict.fromkeys(
        list(sweep["solver"]) + [CEC_NAMES.get(v, v) for v in cec["variant"]]))})
    for scenario, rows in sweep.groupby("scenario", sort=False):
        unit = rows["objective_unit"].iloc[0]
        part = rows.set_index("solver")[["success_rate_pct", "objective_median",
                                         "objective_best", "evaluations", "wall_time_s"]]
        part.columns = [f"{scenario} success (%)", f"{scenario} median ({unit})",
                        f"{scenario} best ({unit})", f"{scenario} evaluations",
                        f"{scenario} wall time (s)"]
        table = table.join(part, on="solver")
    cec = cec.assign(solver=[CEC_NAMES.get(v, v) for v in cec["variant"]]).set_index("solver")
    cec = pd.DataFrame({"CEC success (%)": 100 * cec["success_rate"], "CEC runs": cec["runs"],
                        "CEC never solved": cec["problems_never_solved"].fillna("")})
    return table.join(cec, on="solver")


def main(argv: list[str] | None = None) -> pd.DataFrame:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", type=Path, default=Path("results/peers/tables/summary.csv"))
    parser.add_argument("--cec", type=Path, nargs="+",
                        default=[Path("results/cec_comparison_summary.csv")])
    parser.add_argument("--out", type=Path, default=Path("results"))
    args = parser.parse_args(argv)
    for path in [args.sweep, *args.cec]:
        if not path.is_file():
            parser.error(f"no result file {path}; run the sweep or the benchmark first")
    sweep = pd.read_csv(args.sweep)
    cec = pd.concat([pd.read_csv(p) for p in args.cec], ignore_index=True)
    if cec["variant"].duplicated().any():
        parser.error(f"variant(s) {sorted(set(cec['variant'][cec['variant'].duplicated()]))} "
                     "appear in more than one --cec file")
    table = comparison(sweep, cec)
    write_table(table, args.out, "comparison",
                f"Every solver on the same problem functions, budgets and seeds: the scenarios "
                f"from {args.sweep} (success per SPEC §4; medians over finished runs; best = "
                f"lowest objective of a successful run), CEC 2006 without g20 from "
                f"{', '.join(map(str, args.cec))} (CEC criterion). Empty: not run (IPOPT and the "
                "Hybrid need an NLP view with exact derivatives, which the CEC functions lack).",
                floatfmt=".4g")
    print(table.to_string(index=False))
    return table


if __name__ == "__main__":
    main()
