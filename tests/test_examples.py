"""Every script of ``examples/`` runs as a user would run it, and prints what it promises."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TINY = """name = "tiny"
seeds = 1
[scenarios.planar_reach]
[solvers.PSO]
type = "ConstrainedPSO"
max_iterations = 20
"""


def run(script: str, *args: str, cwd: Path) -> str:
    done = subprocess.run([sys.executable, str(EXAMPLES / script), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_every_example_is_tested():
    tested = set(re.findall(r'run\("(\w+\.py)"', Path(__file__).read_text()))
    assert tested == {p.name for p in EXAMPLES.glob("*.py")}


def test_from_functions_reaches_the_published_optimum_of_g06(tmp_path):
    out = run("from_functions.py", cwd=tmp_path)
    f = float(re.search(r"f = (-?[\d.]+)", out).group(1))
    assert f == pytest.approx(-6961.81387558015, abs=1e-4)


def test_solvers_compared_runs_every_solver_to_success(tmp_path):
    out = run("solvers_compared.py", "single_arm_reach", cwd=tmp_path)
    rows = re.findall(r"^\s*(.+?): success (\w+)\s+objective\s+([\d.e+-]+)", out, re.M)
    assert [label for label, _, _ in rows] == ["paper's PSO", "default swarm", "IPOPT",
                                               "IPOPT, exact Hessian", "Hybrid",
                                               "IPOPT from the swarm"]
    assert all(success == "True" for _, success, _ in rows)
    exact = float(rows[3][2])
    assert exact == pytest.approx(15.86, abs=0.01)  # results/paper: IPOPT's Φ_int, deg²


def test_quickstart_plans_the_dual_arm_reach(tmp_path):
    out = run("quickstart.py", cwd=tmp_path)
    assert "default guess succeeds: False" in out and "success True" in out


def test_paper_experiment_runs_a_config_and_resumes(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY)
    out = run("paper_experiment.py", "tiny.toml", "out", cwd=tmp_path)
    assert "1 runs: 1 now, 0 before, 0 failed" in out
    assert (tmp_path / "out" / "tiny" / "tables" / "summary.md").is_file()
    again = run("paper_experiment.py", "tiny.toml", "out", cwd=tmp_path)
    assert "1 runs: 0 now, 1 before, 0 failed" in again


@pytest.mark.slow
def test_own_robot_tutorial_plans_to_success(tmp_path):
    out = run("own_robot.py", cwd=tmp_path)
    assert "suggested locked_joints: ['panda_finger_joint1', 'panda_finger_joint2']" in out
    assert "Solve_Succeeded" in out and "success True" in out


@pytest.mark.slow
def test_panda_pair_poses_plans_to_success(tmp_path):
    out = run("panda_pair_poses.py", cwd=tmp_path)
    assert "success True" in out
