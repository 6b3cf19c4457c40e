"""The CEC 2006 benchmark's tables: counts and spreads consistent with its runs, and written
again from the runs file alone."""

from __future__ import annotations

import pandas as pd

from experiments import bench_constrained

ARGS = ["--seeds", "3", "--ablation-seeds", "2", "--evaluations", "2000", "--jobs", "1",
        "--problems", "g06,g08", "--variants", "default,paper", "--stem", "c"]


def test_cec_tables_count_successes_and_give_quartiles(tmp_path):
    table, summary = bench_constrained.main([*ARGS, "--out", str(tmp_path)])
    runs = pd.read_csv(tmp_path / "c_runs.csv")
    assert len(runs) == 2 * 3 + 2 * 2
    for row in table.itertuples():
        g = runs[(runs["variant"] == row.variant) & (runs["problem"] == row.problem)]
        assert row.successes == g["solved"].sum() and row.runs == len(g)
        assert (row.median_gap, row.gap_q25, row.gap_q75) == (
            g["gap"].median(), g["gap"].quantile(0.25), g["gap"].quantile(0.75))
    shown = (tmp_path / "c_summary.md").read_text()
    for row in summary.itertuples():
        g = runs[runs["variant"] == row.variant]
        assert row.successes == g["solved"].sum()
        assert f"| {row.successes}/{len(g)} " in shown
        solved = g.loc[g["solved"], "evaluations"]
        assert row.evaluations_to_success_q75 == solved.quantile(0.75)
    first = {name: (tmp_path / f"c_{name}.csv").read_text() for name in ("benchmarks", "summary")}
    for name in first:
        (tmp_path / f"c_{name}.csv").unlink()
    bench_constrained.main([*ARGS, "--out", str(tmp_path), "--summarise"])
    assert {name: (tmp_path / f"c_{name}.csv").read_text() for name in first} == first
