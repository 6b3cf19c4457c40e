"""Bad input to problems, solvers and robots: a ValueError naming the field (and the file)
before any work, and success claimed only where model §4 grants it."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import problems
import solvers
from problems.catalog import SCENARIOS
from problems.scenario import ScenarioProblem
from problems.tasks import StaticTargets
from trajopt.robot import Robot
from trajopt.rollout import NODES

ROOT = Path(__file__).resolve().parent.parent


def unreachable(formulation: str = "penalty"):
    """planar_reach with model §4's θ* = (100°, −40°): beyond reach (e_p ≥ 0.17 m)."""
    scenario = replace(SCENARIOS["planar_reach"], name="planar_unreachable",
                       task=StaticTargets(np.deg2rad([100.0, -40.0])))
    return ScenarioProblem(scenario, formulation=formulation, compiled=False)


@pytest.mark.parametrize("solver", ["ConstrainedPSO", "Ipopt", "Hybrid"])
def test_penalty_formulation_never_claims_an_unreachable_target(solver):
    problem = unreachable()
    options = {"ConstrainedPSO": {"max_iterations": 60},
               "Ipopt": {"compiled": False, "max_iterations": 60},
               "Hybrid": {"pso": {"max_iterations": 30},
                          "ipopt": {"compiled": False, "max_iterations": 30}}}[solver]
    result = solvers.make(solver, **options).solve(problem, seed=0)
    metrics = problem.metrics(result.x, torques=False)
    assert metrics["e_p"] > 0.1  # the target is out of reach
    assert result.feasible  # in the penalty formulation only limits are constraints
    assert result.success is False
    assert result.success == metrics["success"]


def test_success_agrees_with_metrics_on_a_reachable_penalty_problem():
    problem = problems.get("planar_reach", formulation="penalty", compiled=False)
    result = solvers.Ipopt(compiled=False).solve(problem)
    metrics = problem.metrics(result.x, torques=False)
    assert metrics["e_p"] <= 5e-3  # reached, by the model §4 measure
    assert result.success is True and metrics["success"] is True


def test_metrics_and_rollout_reject_a_point_outside_the_box():
    problem = problems.get("planar_reach", tf_mode="variable", tf_bounds=(10.0, 200.0))
    x = problem.default_guess()
    assert problem.metrics(x)["tf"] == pytest.approx(x[-1])
    x[-1] = 1000.0  # t_f far beyond its upper bound of 200 s
    for call in (problem.metrics, problem.rollout):
        with pytest.raises(ValueError,
                           match=r"x\[4\] = 1000.0 is outside the box \[10.0, 200.0\]"):
            call(x)


def test_single_point_functions_reject_two_rows():
    problem = problems.get("planar_reach")
    x = problem.default_guess()
    two = np.vstack([x, x + 0.01])
    for call in (problem.rollout, problem.metrics, problem.execution_time):
        with pytest.raises(ValueError, match=r"x must be one point of shape \(4,\), got 2 rows"):
            call(two)
    with pytest.raises(ValueError, match="x0 must be one point"):
        solvers.Ipopt(compiled=False).solve(problem, x0=two)
    assert problem.metrics(x[None, :])["tf"] == problem.metrics(x)["tf"]  # one row is one point


URDF = (ROOT / "problems" / "robots" / "planar2.urdf").read_text()


@pytest.mark.parametrize(("old", "new", "message"), [
    ('<mass value="10.0"/>', '<mass value="abc"/>',
     "link 'a_link1': inertial mass must be a finite number >= 0, got 'abc'"),
    ('<mass value="10.0"/>', '<mass value="-10.0"/>',
     "link 'a_link1': inertial mass must be a finite number >= 0, got '-10.0'"),
    ('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>',
     "joint 'a_joint1': axis xyz must not be zero"),
    ('<axis xyz="0 0 1"/>', '<axis xyz="0 one 1"/>',
     "joint 'a_joint1': axis xyz must be 3 finite numbers"),
    ('<origin xyz="0.5 0.0 0.0" rpy="0.0 0.0 0.0"/>', '<origin xyz="0.5 nan 0.0"/>',
     "joint 'a_joint1': origin xyz must be 3 finite numbers"),
    ('iyy="0.8333333333333334"', 'iyy="-1"', "link 'a_link1': inertia iyy must be"),
    ('velocity="0.10471975511965978"', 'velocity="fast"', "joint 'a_joint1': limit velocity"),
])
def test_bad_urdf_values_name_file_element_and_field(tmp_path, old, new, message):
    path = tmp_path / "bad.urdf"
    path.write_text(URDF.replace(old, new, 1))
    with pytest.raises(ValueError) as error:
        Robot(path, ["a_ee"], 0.1)
    assert str(path) in str(error.value) and message in str(error.value)


@pytest.mark.parametrize(("options", "field"), [
    ({"steps": 10**9}, "steps"),
    ({"degree": 200}, "degree"),
    ({"check_times": 10**7}, "check_times"),
    ({"tf": 50.0}, "tf"),  # the default "rule" mode has no use for it
    ({"tf_mode": "variable", "tf": 50.0}, "tf"),
])
def test_scenario_options_out_of_range_or_unused_are_rejected(options, field):
    with pytest.raises(ValueError, match=f"option {field} "):
        problems.get("planar_reach", **options)


def test_numpy_integers_are_integers():
    problem = problems.get("planar_reach", steps=np.int64(20), check_times=np.int32(5))
    assert problem.options.steps == 20 and type(problem.options.steps) is int
    assert problem.rollout(problem.default_guess()).t.shape == ((NODES + 1) * 20 + 1,)


@pytest.mark.parametrize("seed", ["abc", 1.5, -1, True])
@pytest.mark.parametrize("solver", ["ConstrainedPSO", "Ipopt", "Hybrid"])
def test_bad_seed_is_named(solver, seed):
    problem = problems.get("planar_reach", compiled=False)
    with pytest.raises(ValueError, match="seed must be None or an integer >= 0"):
        solvers.make(solver).solve(problem, seed=seed)


@pytest.mark.parametrize(("options", "field"), [
    ({"mutation": "False"}, "mutation"),
    ({"keep_swarm": 1}, "keep_swarm"),
    ({"max_evaluations": 39}, "max_evaluations"),  # below the default swarm of 40
    ({"constraint_scale": [1.0, -2.0]}, "constraint_scale"),
    ({"constraint_scale": "big"}, "constraint_scale"),
])
def test_bad_pso_options_are_named(options, field):
    with pytest.raises(ValueError, match=f"option {field} "):
        solvers.ConstrainedPSO(**options)


def test_constraint_scale_of_the_wrong_length_is_named():
    problem = problems.get("planar_reach")
    with pytest.raises(ValueError, match=f"constraint_scale must have 1 or n_con = "
                                         f"{problem.n_con} entries for planar_reach, got 3"):
        solvers.ConstrainedPSO(constraint_scale=[1.0, 2.0, 3.0]).solve(problem, seed=0)
    assert solvers.ConstrainedPSO(constraint_scale=[2.0] * problem.n_con,
                                  max_iterations=2).solve(problem, seed=0).nit == 2


def test_ipopt_options_are_checked_by_ipopt_before_any_work():
    with pytest.raises(ValueError, match="No such IPOPT option: not_an_option"):
        solvers.Ipopt(ipopt_options={"not_an_option": 3})
    with pytest.raises(ValueError, match='"bogus" is not a valid setting for Option: '
                                         "mu_strategy"):
        solvers.Hybrid(ipopt={"ipopt_options": {"mu_strategy": "bogus"}})
    assert solvers.Ipopt(ipopt_options={"mu_strategy": "adaptive"}).options.ipopt_options


@pytest.mark.parametrize("spread", [0.0, -0.1, float("nan"), "0.1"])
def test_ipopt_spread_of_the_random_starts_is_checked(spread):
    with pytest.raises(ValueError, match="option spread "):
        solvers.Ipopt(multistart=3, spread=spread)
