"""The committed ``results/paper-quick`` tables reproduce from the config (Build item 4).

Regenerate them, after a change that moves the numbers, with
``rm -rf results/paper-quick && trajopt run paper-quick --out results`` (finished run files
would otherwise be kept: a sweep resumes).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from experiments import cli

COMMITTED = Path(__file__).resolve().parents[1] / "results" / "paper-quick" / "tables"
KEYS = ["scenario", "solver"]
EXACT = ["runs", "failed", "success_rate_pct", "objective_unit"]
NOT_COMPARED = ["wall_time_s"]  # machine and load dependent
RTOL = 1e-3
# The replays measure round-off (kinematic: ~1e-5 mm) or its exponential growth in an open-loop
# free-floating system (dynamic), not a result: they reproduce to an absolute tolerance, mm.
ATOL = {"replay_kinematic_max_mm": 1e-3, "replay_dynamic_max_mm": 1.0}


def summary_differences(new: pd.DataFrame, old: pd.DataFrame, rtol: float = RTOL) -> list[str]:
    """Where two ``summary.csv`` tables disagree: rows, counts and success rates must be
    equal, every other numeric column within ``rtol`` relative (the replays: or within
    :data:`ATOL`; NaN only against NaN)."""
    if sorted(map(tuple, new[KEYS].values)) != sorted(map(tuple, old[KEYS].values)):
        return [f"rows differ: {sorted(map(tuple, new[KEYS].values))} vs "
                f"{sorted(map(tuple, old[KEYS].values))}"]
    a, b = (t.set_index(KEYS).sort_index() for t in (new, old))
    out = []
    for column in b.columns:
        if column in NOT_COMPARED:
            continue
        if column not in a.columns:
            out.append(f"column {column} is missing")
            continue
        for key in b.index:
            x, y = a.at[key, column], b.at[key, column]
            if column in EXACT or isinstance(y, str):
                same = x == y
            else:
                x, y = float(x), float(y)
                same = (np.isnan(x) and np.isnan(y)) \
                    or abs(x - y) <= max(rtol * abs(y), ATOL.get(column, 0.0))
            if not same:
                out.append(f"{key} {column}: {x!r} vs committed {y!r}")
    return out


def test_summary_differences_finds_a_changed_median_and_success_rate():
    old = pd.read_csv(COMMITTED / "summary.csv")
    assert summary_differences(old.copy(), old) == []
    new = old.copy()
    new.loc[0, "phi_int_deg2"] *= 1 + 2 * RTOL
    new.loc[1, "success_rate_pct"] += 50.0
    new.loc[2, "wall_time_s"] *= 3.0
    found = summary_differences(new, old)
    assert len(found) == 2
    assert "phi_int_deg2" in found[0] + found[1] and "success_rate_pct" in found[0] + found[1]


@pytest.mark.slow
def test_paper_quick_reproduces_the_committed_summary(tmp_path):
    """A minute or a few on 2 cores (more with an empty compile cache)."""
    assert cli.main(["run", "paper-quick", "--out", str(tmp_path), "--no-figures",
                     "--quiet"]) == 0
    new = pd.read_csv(tmp_path / "paper-quick" / "tables" / "summary.csv")
    assert summary_differences(new, pd.read_csv(COMMITTED / "summary.csv")) == []
