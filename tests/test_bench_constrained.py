"""The CEC 2006 benchmark's tables: counts and spreads consistent with its runs, and written
again from the runs file alone."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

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
        gaps = np.sort(g["gap"].to_numpy())
        at = np.interp([0.25, 0.5, 0.75], np.linspace(0, 1, len(gaps)), gaps)
        assert (row.gap_q25, row.median_gap, row.gap_q75) == pytest.approx(tuple(at), rel=1e-12)
    benchmarks = (tmp_path / "c_benchmarks.md").read_text()
    assert "3 seeds for the default swarm, 2 for the other rows" in benchmarks
    for row in table.itertuples():
        assert f"| {row.successes}/{row.runs} " in benchmarks
        assert f"{row.median_gap:.4g} [{row.gap_q25:.4g}, {row.gap_q75:.4g}]" in benchmarks
    shown = (tmp_path / "c_summary.md").read_text()
    for row in summary.itertuples():
        g = runs[runs["variant"] == row.variant]
        assert row.successes == g["solved"].sum()
        assert f"| {row.successes}/{len(g)} " in shown
        solved = np.sort(g.loc[g["solved"], "evaluations"].to_numpy())
        if len(solved):  # the quartiles, by their definition (linear between order statistics)
            at = np.interp([0.25, 0.5, 0.75], np.linspace(0, 1, len(solved)), solved)
            assert (row.evaluations_to_success_q25, row.median_evaluations_to_success,
                    row.evaluations_to_success_q75) == pytest.approx(tuple(at), rel=1e-12)
    first = {name: (tmp_path / f"c_{name}.csv").read_text() for name in ("benchmarks", "summary")}
    for name in first:
        (tmp_path / f"c_{name}.csv").unlink()
    bench_constrained.main([*ARGS, "--out", str(tmp_path), "--summarise"])  # the file alone
    assert {name: (tmp_path / f"c_{name}.csv").read_text() for name in first} == first
