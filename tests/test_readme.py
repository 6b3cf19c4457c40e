"""The README is a front page whose code runs and whose numbers come from ``results/``."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pandas as pd

from experiments.tables import headline

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def test_readme_is_a_front_page():
    assert len(README.splitlines()) <= 200
    assert "SPEC" not in README


def test_readme_table_is_the_headline_of_the_committed_paper_run():
    summary = pd.read_csv(ROOT / "results" / "paper" / "tables" / "summary.csv")
    assert headline(summary) in README


def test_readme_links_point_into_the_repository():
    for target in re.findall(r"\]\(((?!https?:)[^)#]+)", README):
        assert (ROOT / target).exists(), target


def test_readme_python_runs(tmp_path):
    """Each Python block of the README, as a user would paste it, in a fresh interpreter."""
    blocks = re.findall(r"```python\n(.*?)```", README, re.S)
    assert len(blocks) == 2
    for block in blocks:
        done = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, capture_output=True,
                              text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-3000:]
        assert "True" in done.stdout or "Solve_Succeeded" in done.stdout, done.stdout
