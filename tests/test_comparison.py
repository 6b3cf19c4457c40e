"""The comparison table joins the sweep's and the CEC benchmark's summaries by solver."""

from __future__ import annotations

import pandas as pd
import pytest

from experiments.comparison import comparison, main


def _sweep() -> pd.DataFrame:
    rows = []
    for scenario, unit in (("dual_arm_reach", "deg²"), ("planar_reach", "deg²")):
        for k, solver in enumerate(("ConstrainedPSO", "Hybrid", "cma_es")):
            rows.append({"scenario": scenario, "solver": solver, "objective_unit": unit,
                         "successes": k, "objective_median": 1.0 + k,
                         "objective_q25": 0.75 + k, "objective_q75": 1.5 + k,
                         "objective_best": 0.5 + k, "evaluations": 1000 * k,
                         "wall_time_s": 3.0 * k, "runs": 10})
    return pd.DataFrame(rows)


def _cec() -> pd.DataFrame:
    return pd.DataFrame({"variant": ["default", "paper", "cma_es"], "runs": [230, 230, 230],
                         "success_rate": [210 / 230, 46 / 230, 175 / 230],
                         "problems_never_solved": ["g02", "g01, g02", None]})


def test_rows_join_by_solver_and_cec_variants_take_the_sweep_labels():
    table = comparison(_sweep(), _cec()).set_index("solver")
    assert list(table.index) == ["ConstrainedPSO", "Hybrid", "cma_es", "ConstrainedPSO-paper"]
    assert table.loc["cma_es", "planar_reach successes"] == 2
    assert table.loc["Hybrid", "dual_arm_reach median (deg²)"] == 2.0
    assert table.loc["Hybrid", "dual_arm_reach q75 (deg²)"] == 2.5
    assert table.loc["cma_es", "dual_arm_reach evaluations"] == 2000
    assert table.loc["ConstrainedPSO", "CEC successes"] == 210
    assert table.loc["cma_es", "CEC never solved"] == ""
    assert pd.isna(table.loc["Hybrid", "CEC successes"])  # no NLP view on CEC: not run
    assert pd.isna(table.loc["ConstrainedPSO-paper", "dual_arm_reach successes"])


def test_command_writes_csv_and_markdown(tmp_path):
    _sweep().to_csv(tmp_path / "sweep.csv", index=False)
    _cec().iloc[:2].to_csv(tmp_path / "a.csv", index=False)
    _cec().iloc[2:].to_csv(tmp_path / "b.csv", index=False)
    main(["--sweep", str(tmp_path / "sweep.csv"), "--cec", str(tmp_path / "a.csv"),
          str(tmp_path / "b.csv"), "--out", str(tmp_path)])
    written = pd.read_csv(tmp_path / "comparison.csv")
    assert written.shape[0] == 4 and "CEC successes" in written
    text = (tmp_path / "comparison.md").read_text()
    assert "| solver" in text and "| 2/10 " in text and "| 175/230 " in text
    assert "2 [1.75, 2.5]" in text  # the Hybrid's median [quartiles] on dual_arm_reach


def test_missing_file_and_repeated_variant_are_errors(tmp_path):
    with pytest.raises(SystemExit):
        main(["--sweep", str(tmp_path / "none.csv"), "--out", str(tmp_path)])
    _sweep().to_csv(tmp_path / "sweep.csv", index=False)
    _cec().to_csv(tmp_path / "a.csv", index=False)
    with pytest.raises(SystemExit):
        main(["--sweep", str(tmp_path / "sweep.csv"), "--cec", str(tmp_path / "a.csv"),
              str(tmp_path / "a.csv"), "--out", str(tmp_path)])
