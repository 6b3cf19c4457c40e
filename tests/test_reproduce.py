"""The committed ``results/paper-quick`` tables reproduce from the config, bit for bit.

Regenerate them, after a change that moves the numbers, with
``rm -rf results/paper-quick && trajopt run paper-quick --out results`` (finished run files
would otherwise be kept: a sweep resumes).

The slow test runs the experiment as another processor would: OpenBLAS told to choose other
kernels (``OPENBLAS_CORETYPE=Sandybridge``, which :mod:`trajopt.blas` must override), the
generated code built for SSE2 instead of AVX2 or AVX-512 (``TRAJOPT_SIMD=sse2``) and numpy's
AVX-512 code switched off, as on an AVX2 processor (``NPY_DISABLE_CPU_FEATURES``). Every column
but the wall time must equal the committed one exactly.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import NUMPY_AVX512

COMMITTED = Path(__file__).resolve().parents[1] / "results" / "paper-quick" / "tables"
KEYS = ["scenario", "solver"]
NOT_COMPARED = ["wall_time_s"]  # machine and load dependent
ANOTHER_PROCESSOR = {"OPENBLAS_CORETYPE": "Sandybridge", "TRAJOPT_SIMD": "sse2"}
if NUMPY_AVX512:  # numpy's own code for exp, log, power ... on this processor
    ANOTHER_PROCESSOR["NPY_DISABLE_CPU_FEATURES"] = " ".join(NUMPY_AVX512)


def summary_differences(new: pd.DataFrame, old: pd.DataFrame) -> list[str]:
    """Where two ``summary.csv`` tables disagree: the same rows, and every column but the wall
    time equal (NaN only against NaN)."""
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
            same = x == y if isinstance(y, str) else \
                (np.isnan(float(x)) and np.isnan(float(y))) or float(x) == float(y)
            if not same:
                out.append(f"{key} {column}: {x!r} vs committed {y!r}")
    return out


def test_summary_differences_finds_a_last_bit_and_a_success_rate():
    old = pd.read_csv(COMMITTED / "summary.csv")
    assert summary_differences(old.copy(), old) == []
    new = old.copy()
    new.loc[0, "phi_int_deg2"] = np.nextafter(new.loc[0, "phi_int_deg2"], np.inf)
    new.loc[1, "success_rate_pct"] += 50.0
    new.loc[2, "wall_time_s"] *= 3.0
    found = summary_differences(new, old)
    assert len(found) == 2
    assert "phi_int_deg2" in found[0] + found[1] and "success_rate_pct" in found[0] + found[1]


@pytest.mark.slow
def test_paper_quick_reproduces_the_committed_summary_as_another_processor(tmp_path):
    """A few minutes on 2 cores (more with an empty compile cache: SSE2 kernels are built)."""
    env = {**os.environ, **ANOTHER_PROCESSOR}
    run = subprocess.run([sys.executable, "-m", "experiments.cli", "run", "paper-quick",
                          "--out", str(tmp_path), "--no-figures", "--quiet"], env=env,
                         capture_output=True, text=True, timeout=3600)
    assert run.returncode == 0, run.stderr[-3000:]
    new = pd.read_csv(tmp_path / "paper-quick" / "tables" / "summary.csv")
    assert summary_differences(new, pd.read_csv(COMMITTED / "summary.csv")) == []
