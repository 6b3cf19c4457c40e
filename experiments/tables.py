"""Tables of a run directory, per scenario × solver (model §7), from the run files alone.

``tables/runs.csv`` has one row per run (display units; ``d_min_nodes_m`` is the smallest
clearance over every rollout node, where ``d_min_m`` is over the collision-check times).
``tables/summary.{csv,md,tex}`` has, per scenario × solver: runs, failed runs, successes
and success rate, the objective's median, IQR (and its quartiles) and best, and the medians of
Φ_int (deg²), Φ_f and Φ_max (deg), e_p (mm), e_o (deg), d_min (m), t_f (s), evaluations and
wall time (s), and the largest distance (mm) between the rollout's final end-effector
positions and those of the plan replayed by Pinocchio (kinematic and dynamic, see
:func:`experiments.runs.replay`). Medians are over the runs that finished (failed runs are
only counted); the objective is Φ_int in deg² or t_f in s, as the scenario minimises. The
Markdown and LaTeX tables show success as a count and the objective with its quartiles.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from experiments import runs
from experiments.report import SPREAD, counts, spreads, write_table
from problems.options import DEG

# run-table column: (metric key, factor from SI to the display unit)
COLUMNS = {
    "phi_int_deg2": ("phi_int", 1 / DEG**2),
    "phi_f_deg": ("phi_f", 1 / DEG),
    "phi_max_deg": ("phi_max", 1 / DEG),
    "e_p_mm": ("e_p", 1e3),
    "e_o_deg": ("e_o", 1 / DEG),
    "d_min_m": ("d_min", 1.0),
    "d_min_nodes_m": ("d_min_nodes", 1.0),
    "tf_s": ("tf", 1.0),
    "torque_max_Nm": ("torque_max", 1.0),
    "violation": ("violation", 1.0),
}
OBJECTIVE_UNITS = {"phi_int": ("deg²", 1 / DEG**2), "tf": ("s", 1.0)}
SUMMARY_MEDIANS = ["phi_int_deg2", "phi_f_deg", "phi_max_deg", "e_p_mm", "e_o_deg", "d_min_m",
                   "tf_s", "evaluations", "wall_time_s"]


def run_table(run_dir: Path) -> pd.DataFrame:
    """One row per trusted run record (finished or failed; :func:`runs.checked_records`),
    metrics in display units; ``attrs["flagged"]`` says which files were left out and why."""
    rows = []
    kept, flagged = runs.checked_records(Path(run_dir))
    for record in kept:
        row = {k: record.get(k) for k in ("id", "scenario", "solver", "solver_type", "seed",
                                          "state")}
        metrics = record.get("metrics") or {}
        result = record.get("result") or {}
        objective = (record.get("geometry") or {}).get("objective")
        unit, factor = OBJECTIVE_UNITS.get(objective, ("", 1.0))
        row["success"] = bool(metrics.get("success", False))
        row["objective"] = _scaled(metrics.get("objective"), factor)
        row["objective_unit"] = unit
        for column, (key, scale) in COLUMNS.items():
            row[column] = _scaled(metrics.get(key), scale)
        replay = record.get("replay") or {}
        for kind in ("kinematic", "dynamic"):
            row[f"replay_{kind}_ee_mm"] = _scaled(replay.get(f"{kind}_ee_pos_m"), 1e3)
            row[f"replay_{kind}_attitude_deg"] = _scaled(replay.get(f"{kind}_attitude_rad"),
                                                         1 / DEG)
        row["evaluations"] = result.get("nfev")
        row["iterations"] = result.get("nit")
        row["wall_time_s"] = result.get("wall_time")
        row["status"] = result.get("status")
        rows.append(row)
    if not rows:
        why = "".join(f"\n  {line}" for line in flagged)
        raise FileNotFoundError(f"{run_dir}: no trusted run files under "
                                f"{Path(run_dir) / 'runs'}{why}")
    table = pd.DataFrame(rows)
    table.attrs["flagged"] = flagged
    return table


def summary_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per scenario × solver (in the order they first appear) from :func:`run_table`."""
    out = []
    for (scenario, solver), group in table.groupby(["scenario", "solver"], sort=False):
        done = group[group["state"] == "done"]
        objective = done["objective"].astype(float)
        row = {"scenario": scenario, "solver": solver, "runs": len(group),
               "failed": int((group["state"] != "done").sum()),
               "successes": int(done["success"].sum()),
               "success_rate_pct": 100.0 * done["success"].sum() / len(group),
               "objective_unit": group["objective_unit"].iloc[0],
               "objective_median": objective.median(),
               "objective_iqr": objective.quantile(0.75) - objective.quantile(0.25),
               "objective_q25": objective.quantile(0.25),
               "objective_q75": objective.quantile(0.75),
               "objective_best": _best(done)}
        for column in SUMMARY_MEDIANS:
            row[column] = done[column].astype(float).median()
        for kind in ("kinematic", "dynamic"):
            row[f"replay_{kind}_max_mm"] = done[f"replay_{kind}_ee_mm"].astype(float).max()
        out.append(row)
    return pd.DataFrame(out)


def shown_summary(summary: pd.DataFrame) -> pd.DataFrame:
    """The summary as its Markdown and LaTeX tables show it: success as a count of the runs
    ("9/10"), the objective's median with its interquartile range ("0.2 [0.1, 0.4]": the 25 %
    and 75 % quantiles over the finished runs), so that a table says how sure it is."""
    shown = summary.drop(columns=["successes", "success_rate_pct", "objective_median",
                                  "objective_iqr"])
    shown.insert(3, "success", counts(summary["successes"], summary["runs"]))
    shown.insert(5, "objective", spreads(summary["objective_median"], summary["objective_q25"],
                                         summary["objective_q75"]))
    return shown.drop(columns=["objective_q25", "objective_q75"])


def headline(summary: pd.DataFrame) -> str:
    """The summary as one compact Markdown table, a row per solver and a column per scenario:
    successes of the runs and the objective's median (the README's table)."""
    scenarios = list(dict.fromkeys(summary["scenario"]))
    units = {s: summary.loc[summary["scenario"] == s, "objective_unit"].iloc[0]
             for s in scenarios}
    lines = ["| solver | " + " | ".join(f"`{s}` ({units[s]})" for s in scenarios) + " |",
             "|---" * (len(scenarios) + 1) + "|"]
    for solver in dict.fromkeys(summary["solver"]):
        cells = []
        for s in scenarios:
            row = summary[(summary["scenario"] == s) & (summary["solver"] == solver)]
            cells.append("" if row.empty else
                         f"{counts(row['successes'], row['runs'])[0]}, "
                         f"{row['objective_median'].iloc[0]:.4g}")
        lines.append(f"| {solver} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _best(done: pd.DataFrame) -> float:
    """Lowest objective among successful runs (NaN when none succeeded)."""
    ok = done.loc[done["success"], "objective"].astype(float)
    return float(ok.min()) if len(ok) else float("nan")


HEADERS = {
    "scenario": "scenario", "solver": "solver", "runs": "runs", "failed": "failed",
    "success_rate_pct": "success (%)", "objective_unit": "objective unit",
    "success": "success (runs)", "objective": f"objective {SPREAD}",
    "objective_median": "objective median", "objective_iqr": "objective IQR",
    "objective_best": "objective best (successful)", "phi_int_deg2": "Φ_int (deg²)",
    "phi_f_deg": "Φ_f (deg)", "phi_max_deg": "Φ_max (deg)", "e_p_mm": "e_p (mm)",
    "e_o_deg": "e_o (deg)", "d_min_m": "d_min (m)", "tf_s": "t_f (s)",
    "evaluations": "evaluations", "wall_time_s": "wall time (s)",
    "replay_kinematic_max_mm": "kinematic replay Δ max (mm)",
    "replay_dynamic_max_mm": "dynamic replay Δ max (mm)",
}


def write_tables(run_dir: Path) -> pd.DataFrame:
    """Write ``tables/runs.csv`` and ``tables/summary.{csv,md,tex}``; returns the summary."""
    run_dir = Path(run_dir)
    table = run_table(run_dir)
    summary = summary_table(table)
    out = run_dir / "tables"
    out.mkdir(exist_ok=True)
    table.to_csv(out / "runs.csv", index=False)
    caption = (f"{run_dir.name}: per scenario × solver; success per model §4 (successful of all "
               "runs); objective = Φ_int (deg²) or t_f (s), median [25 %, 75 % quantiles] over "
               "finished runs; other columns are medians over finished "
               "runs; best = lowest objective of a successful run; replay = largest end-effector "
               "difference to the plan replayed by Pinocchio, kinematically (zero momentum) "
               "and through its forward dynamics (open loop).")
    flagged = table.attrs.get("flagged", [])
    if flagged:
        caption += f" Left out: {len(flagged)} run file(s), see flagged.txt."
    write_table(summary, out, "summary", caption, ".4g", HEADERS, latex=True,
                shown=shown_summary(summary))
    flagged_file = out / "flagged.txt"
    if flagged:
        flagged_file.write_text("".join(f"{line}\n" for line in flagged))
    else:
        flagged_file.unlink(missing_ok=True)
    summary.attrs["flagged"] = flagged
    return summary


def _scaled(value, factor: float) -> float:
    return float("nan") if value is None else float(value) * factor
