"""Planning for real robots end to end: define, solve, model §4 success, Pinocchio replay."""

from __future__ import annotations

import numpy as np
import pytest
from test_define import READY, STAR, pair, poses

import problems
from experiments.runs import replay
from problems.define import UnreachableGoalWarning
from problems.robots import SPACECRAFT_HALF, load
from solvers import Hybrid, Ipopt

KINOVA_START = np.array([0.0, 2.9, 1.3, -2.0, 1.4, 0.0])  # rad; joints 1, 4, 6 continuous
KINOVA_STAR = np.array([0.5, 2.5, 1.6, -1.5, 1.9, 0.5])


def kinova_reach(targets) -> problems.ScenarioProblem:
    return problems.define(load("kinova"), KINOVA_START, targets, capsule_radius=0.05,
                           base_box=SPACECRAFT_HALF, compiled=False)


def assert_planned(p: problems.ScenarioProblem, x: np.ndarray) -> None:
    """model §4 success, and the plan replayed by Pinocchio with zero momentum ends where the
    CasADi rollout says (≤ 1e-6 m and rad)."""
    m = p.metrics(x, torques=False)
    assert m["success"], {k: m[k] for k in ("e_p", "e_o", "violation")}
    assert m["e_p"] <= 5e-3 and m["e_o"] <= np.deg2rad(0.5)
    check = replay(p, p.rollout(x))
    assert check["kinematic_ee_pos_m"] <= 1e-6 and check["kinematic_attitude_rad"] <= 1e-6


def test_kinova_with_continuous_joints_plans_a_reach():
    p = kinova_reach(KINOVA_STAR)
    naive = p.metrics(p.straight_guess(KINOVA_STAR), torques=False)
    assert naive["e_p"] > 0.02 and not naive["success"]  # the base moves: planning is needed
    result = Ipopt(compiled=False).solve(p)  # the VM: no derivative build in the default suite
    assert result.status == "Solve_Succeeded" and result.success
    assert_planned(p, result.x)


def test_unreachable_pose_ends_infeasible_and_claims_no_success():
    far = problems.Pose([3.0, 0.0, 0.0], np.eye(3))  # 3 m out: beyond the 1 m arm
    with pytest.warns(UnreachableGoalWarning, match="arm a: the fixed-base IK misses its goal"):
        p = kinova_reach([far])
    result = Ipopt(max_iterations=60, compiled=False).solve(p)
    assert not result.success and not result.feasible and result.violation > 1.0
    assert not p.metrics(result.x, torques=False)["success"]


@pytest.mark.slow
def test_panda_pair_reaches_pose_targets_with_ipopt_and_the_hybrid():
    p = problems.define(pair(), np.concatenate([READY, READY]), poses(STAR),
                        capsule_radius=0.06, base_box=SPACECRAFT_HALF)
    for solver in (Ipopt(compiled=False), Hybrid(ipopt={"compiled": False})):
        result = solver.solve(p, seed=0)
        assert result.success, (type(solver).__name__, result.status)
        assert_planned(p, result.x)
