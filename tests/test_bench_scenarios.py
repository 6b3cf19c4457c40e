"""The scenario benchmark: budgets respected, summary consistent with its runs."""

from __future__ import annotations

import pandas as pd
import pytest

from experiments import bench_scenarios


def test_scenario_benchmark_writes_runs_and_summary(tmp_path):
    table = bench_scenarios.main(["--seeds", "2", "--evaluations", "800", "--scenarios",
                                  "planar_reach", "--variants", "default,paper,exact_jacobian",
                                  "--out", str(tmp_path), "--stem", "s"])
    runs = pd.read_csv(tmp_path / "s_runs.csv")
    assert len(runs) == 6 and (runs["evaluations"] <= 800).all()
    njev = runs.groupby("variant")["njev"].min()
    assert njev["paper"] == 0  # model §5: no derivatives
    assert njev["default"] == 0 and njev["exact_jacobian"] > 0  # differences unless asked
    for variant, g in runs.groupby("variant"):
        row = table[table["variant"] == variant].iloc[0]
        assert row["successes"] == g["success"].sum() and row["runs"] == 2
        assert row["median_phi_int_deg2"] == g["phi_int_deg2"].median()
        lo, hi = g["phi_int_deg2"].min(), g["phi_int_deg2"].max()  # the objective, deg²
        assert row["objective_unit"] == "deg²"
        # two runs: the quartiles lie a quarter of the way in from each end
        assert row["objective_q25"] == pytest.approx(lo + (hi - lo) / 4, rel=1e-12)
        assert row["objective_q75"] == pytest.approx(hi - (hi - lo) / 4, rel=1e-12)
    shown = (tmp_path / "s_summary.md").read_text()
    assert shown.count("planar_reach") == 3
    for row in table.itertuples():
        assert f"| {row.successes}/2 " in shown
        assert f"{row.objective_median:.4g} [{row.objective_q25:.4g}, {row.objective_q75:.4g}]" \
            in shown
    first = (tmp_path / "s_summary.csv").read_text()
    (tmp_path / "s_summary.csv").unlink()
    again = bench_scenarios.main(["--evaluations", "800", "--out", str(tmp_path), "--stem", "s",
                                  "--summarise"])  # from the runs file alone
    assert "2 seeds, at most 800 evaluations" in (tmp_path / "s_summary.md").read_text()
    assert (tmp_path / "s_summary.csv").read_text() == first
    pd.testing.assert_frame_equal(again, table)
