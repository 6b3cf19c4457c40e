"""One comparison table of every solver on the scenarios and on CEC 2006, from result files.

Reads the summary table of a sweep (``trajopt run peers``: per scenario × solver) and the
per-variant summaries of :mod:`experiments.bench_constrained` runs (CEC 2006, one or more files),
and writes ``<out>/comparison.{csv,md}``: one row per solver; per scenario its model §4 success
count, objective median with its quartiles, best (successful) objective, median evaluations and
median wall time; on CEC 2006 its success count and the problems it never solved. A solver with
no row in one source has empty cells there (IPOPT and the Hybrid need an NLP view with exact
derivatives, which the CEC functions do not have).

    python -m experiments.comparison [--sweep results/peers/tables/summary.csv]
        [--cec results/cec_comparison_summary.csv ...] [--out results]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from experiments.report import SPREAD, counts, spreads, write_table

CEC_NAMES = {"default": "ConstrainedPSO", "paper": "ConstrainedPSO-paper"}
"""Sweep labels of the :mod:`experiments.bench_constrained` variants whose names differ (the peers
carry their solver type name in both)."""


def comparison(sweep: pd.DataFrame, cec: pd.DataFrame) -> pd.DataFrame:
    """One row per solver (in the sweep's order, then CEC-only ones): per scenario
    ``<scenario> successes``, ``… runs``, ``… median (unit)``, ``… q25 (unit)``, ``… q75
    (unit)``, ``… best (unit)``, ``… evaluations``, ``… wall time (s)``, then ``CEC
    successes``, ``CEC runs`` and ``CEC never solved``."""
    table = pd.DataFrame({"solver": list(dict.fromkeys(
        list(sweep["solver"]) + [CEC_NAMES.get(v, v) for v in cec["variant"]]))})
    for scenario, rows in sweep.groupby("scenario", sort=False):
        unit = rows["objective_unit"].iloc[0]
        part = rows.set_index("solver")[["successes", "runs", "objective_median",
                                         "objective_q25", "objective_q75", "objective_best",
                                         "evaluations", "wall_time_s"]]
        part.columns = [f"{scenario} successes", f"{scenario} runs",
                        f"{scenario} median ({unit})",
                        f"{scenario} q25 ({unit})", f"{scenario} q75 ({unit})",
                        f"{scenario} best ({unit})", f"{scenario} evaluations",
                        f"{scenario} wall time (s)"]
        table = table.join(part, on="solver")
    cec = cec.assign(solver=[CEC_NAMES.get(v, v) for v in cec["variant"]]).set_index("solver")
    successes = (cec["success_rate"] * cec["runs"]).round().astype(int)  # the share is k/runs
    cec = pd.DataFrame({"CEC successes": successes, "CEC runs": cec["runs"],
                        "CEC never solved": cec["problems_never_solved"].fillna("")})
    return table.join(cec, on="solver")


def shown(table: pd.DataFrame) -> pd.DataFrame:
    """The comparison as its Markdown table shows it: successes of the runs ("9/10"), the
    objective as median [25 %, 75 % quantiles]; empty where a solver was not run."""
    out = pd.DataFrame({"solver": table["solver"]})
    groups = [c[: -len(" successes")] for c in table.columns if c.endswith(" successes")]
    for group in groups:
        done = table[f"{group} runs"].notna()
        out[f"{group} success"] = [counts([k], [n])[0] if ok else "" for k, n, ok in zip(
            table[f"{group} successes"], table[f"{group} runs"], done, strict=True)]
        if group == "CEC":
            out["CEC never solved"] = table["CEC never solved"].fillna("")
            continue
        unit = next(c for c in table.columns if c.startswith(f"{group} median ("))[
            len(f"{group} median "):]
        out[f"{group} {SPREAD} {unit}"] = spreads(*(table[f"{group} {q} {unit}"]
                                                      for q in ("median", "q25", "q75")))
        for column in (f"{group} best {unit}", f"{group} evaluations",
                       f"{group} wall time (s)"):
            out[column] = table[column]
    return out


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
                f"from {args.sweep} (success per model §4; medians over finished runs; best = "
                f"lowest objective of a successful run), CEC 2006 without g20 from "
                f"{', '.join(map(str, args.cec))} (CEC criterion). Empty: not run (IPOPT and the "
                "Hybrid need an NLP view with exact derivatives, which the CEC functions lack).",
                floatfmt=".4g", shown=shown(table))
    print(table.to_string(index=False))
    return table


if __name__ == "__main__":
    main()
