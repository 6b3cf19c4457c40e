"""Scenario problems (model §4, §8): well-posed tasks, consistent evaluation, replay, bad input."""

from __future__ import annotations

import functools
import math
import warnings

import numpy as np
import pytest
from test_rollout import rotation_angle

import problems
import trajopt.codegen as codegen
from problems.analysis import SUCCESS
from problems.statement import CAPSULE_RADIUS
from trajopt import pinocchio_reference as ref

NAMES = ["dual_arm_reach", "dual_arm_reactionless", "dual_arm_capture",
         "dual_arm_capture_tumbling", "single_arm_reach", "planar_reach"]


@functools.cache
def problem(name: str, **options) -> problems.ScenarioProblem:
    return problems.get(name, **options)


def random_points(p: problems.ScenarioProblem, m: int, rng: np.random.Generator) -> np.ndarray:
    """Random x near the straight line to the fixed-base IK solution (realistic motions)."""
    center = p.default_guess()
    width = (p.upper - p.lower) * 0.1
    return np.clip(center + rng.normal(size=(m, p.n_var)) * width, p.lower, p.upper)


def test_names_and_sizes():
    assert problems.names() == NAMES
    assert problem("dual_arm_reach").n_var == 42
    assert problem("dual_arm_capture").n_var == 57  # P₃, P₄, P₆, θ_f per joint, and t_f
    assert problem("planar_reach").n_var == 4


@pytest.mark.parametrize("name", NAMES)
def test_start_and_goal_are_valid_and_need_planning(name):
    p = problem(name)
    r = p.robot
    ik, err = p.fixed_base_ik()
    assert err["e_p"] < 1e-9 and err["e_o"] < 1e-9, "the fixed-base IK reaches the goals"
    goal = getattr(p.scenario.task, "theta_star", ik)
    for theta in (p.scenario.theta0, goal, ik):
        assert np.all(theta >= r.lower) and np.all(theta <= r.upper)
        if p.transcription.clearance is not None:
            assert np.array(p.transcription.clearance(theta)).min() >= p.options.d_safe
    naive = p.metrics(p.straight_guess(goal), torques=False)
    assert not naive["success"]
    assert naive["e_p"] > 10 * SUCCESS["position"]  # the floating base moved the hands away


@pytest.mark.parametrize("name", ["dual_arm_reach", "single_arm_reach", "planar_reach"])
def test_naive_motion_succeeds_with_a_fixed_base(name):
    p = problem(name, base="fixed")
    m = p.metrics(p.straight_guess(p.scenario.task.theta_star), torques=False)
    assert m["e_p"] < 1e-12 and m["phi_f"] < 1e-12 and m["success"]


@pytest.mark.parametrize("name", NAMES)
def test_evaluate_agrees_with_metrics_and_rollout(name, rng):
    p = problem(name)
    X = random_points(p, 5, rng)
    F, G = p.evaluate(X)
    assert F.shape == (5,) and G.shape == (5, p.n_con)
    for x, f, g in zip(X, F, G, strict=True):
        m = p.metrics(x, torques=False)
        assert m["F"] == pytest.approx(f, rel=1e-9, abs=1e-12)
        assert m["violation"] == pytest.approx(max(0.0, g.max()), rel=1e-9, abs=1e-12)
        traj = p.rollout(x)
        assert traj.tf == pytest.approx(m["tf"], rel=1e-12)
        goals = p.goal_frames(traj.tf)
        for a, arm in enumerate(p.robot.arms):
            e_p = np.linalg.norm(traj.ee_pos[-1, a] - goals[a][0])
            assert m[f"e_p_{arm.name}"] == pytest.approx(e_p, rel=1e-9, abs=1e-12)
        assert m["phi_f"] == pytest.approx(traj.attitude_angle()[-1], rel=1e-9, abs=1e-12)
        assert m["phi_max"] == pytest.approx(traj.attitude_angle().max(), rel=1e-9, abs=1e-12)
        if p.transcription.clearance is not None:  # d_min at the check times, by coal
            geom = ref.capsule_geometry(p.robot, p.scenario.capsule_links, CAPSULE_RADIUS,
                                        (0.5, 0.5, 0.5))
            tau = np.linspace(0, 1, p.options.check_times)
            thetas = p.transcription.bezier.sample(traj.control_points, traj.tf, tau)[0]
            d_min = min(ref.capsule_clearances(p.robot, geom, th).min() for th in thetas)
            assert m["d_min"] == pytest.approx(d_min, abs=1e-9)


@pytest.mark.parametrize("name", ["dual_arm_reach", "dual_arm_capture"])
def test_batched_equals_one_by_one_and_compiled_equals_vm(name, rng):
    p, vm = problem(name), problem(name, compiled=False)
    X = random_points(p, 6, rng)
    F, G = p.evaluate(X)
    for i in range(len(X)):
        f1, g1 = p.evaluate(X[i])
        np.testing.assert_array_equal(f1[0], F[i])
        np.testing.assert_array_equal(g1[0], G[i])
    F_vm, G_vm = vm.evaluate(X)
    np.testing.assert_allclose(F_vm, F, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(G_vm, G, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name, compiled", [("planar_reach", True), ("single_arm_reach", True),
                                            ("dual_arm_capture", False)])
def test_jacobian_matches_central_differences(name, compiled, rng):
    """The exact, batched Jacobian against central differences of ``evaluate`` (step 1e-6: the
    error is O(h²) ≈ 1e-12 times the third derivative, plus round-off ≈ 1e-16/h ≈ 1e-10)."""
    p = problem(name, compiled=compiled)
    X = random_points(p, 3, rng)
    dF, dG = p.jacobian(X)
    assert p.has_jacobian and dF.shape == (3, p.n_var) and dG.shape == (3, p.n_con, p.n_var)
    h = 1e-6
    for i, x in enumerate(X):
        steps = np.eye(p.n_var) * h
        Fp, Gp = p.evaluate(x + steps)
        Fm, Gm = p.evaluate(x - steps)
        fd_F, fd_G = (Fp - Fm) / (2 * h), ((Gp - Gm) / (2 * h)).T
        np.testing.assert_allclose(dF[i], fd_F, rtol=1e-5, atol=1e-6 * np.abs(fd_F).max())
        np.testing.assert_allclose(dG[i], fd_G, rtol=1e-5, atol=1e-6 * np.abs(fd_G).max())
    one_by_one = [p.jacobian(x) for x in X]  # batched rows are the single-point Jacobians
    np.testing.assert_allclose(np.concatenate([j[1] for j in one_by_one]), dG, rtol=1e-12,
                               atol=1e-12)


def test_vm_fallback_without_a_compiler(monkeypatch, rng):
    reference = problem("planar_reach")
    monkeypatch.setattr(codegen, "find_compiler", lambda: None)
    p = problems.get("planar_reach")
    X = random_points(p, 4, rng)
    with pytest.warns(RuntimeWarning, match="no C compiler"):
        F, G = p.evaluate(X)
    F_ref, G_ref = reference.evaluate(X)
    np.testing.assert_allclose(F, F_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(G, G_ref, rtol=1e-9, atol=1e-9)


def bezier(control_points: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """θ(τ) and dθ/dτ from the textbook Bernstein sums (independent of trajopt.bezier)."""
    n = control_points.shape[1] - 1
    b = [math.comb(n, k) * (1 - tau) ** (n - k) * tau**k for k in range(n + 1)]
    db = [math.comb(n - 1, k) * (1 - tau) ** (n - 1 - k) * tau**k for k in range(n)]
    diff = n * np.diff(control_points, axis=1)
    return control_points @ b, diff @ db


def test_trajectory_replays_through_pinocchio(rng):
    p = problem("dual_arm_reach")
    x = random_points(p, 1, rng)[0]
    traj = p.rollout(x)
    tf = traj.tf

    def motion(t: float):
        theta, dtheta = bezier(traj.control_points, t / tf)
        return theta, dtheta / tf, None

    quat = ref.replay_kinematics(p.robot, motion, tf)
    assert rotation_angle(quat, traj.base_quat[-1]) < 1e-6
    r_g = ref.system_com(p.robot, traj.theta[0])
    base = ref.base_pose_from_com(p.robot, motion(tf)[0], quat, r_g)
    ee_pos, ee_rot = ref.ee_poses(p.robot, motion(tf)[0], quat, base)
    np.testing.assert_allclose(ee_pos, traj.ee_pos[-1], atol=1e-6)
    np.testing.assert_allclose(ee_rot, traj.ee_rot[-1], atol=1e-6)
    assert traj.attitude_angle()[-1] > 1e-3


def test_penalty_formulation_is_the_weighted_sum(rng):
    p = problem("dual_arm_reach", formulation="penalty")
    x = random_points(p, 1, rng)[0]
    m = p.metrics(x, torques=False)
    o = p.options
    expected = m["phi_int"] / math.radians(1.0) ** 2
    for arm in ("a", "b"):
        expected += o.penalty_weight * (m[f"e_p_{arm}"] ** 2 / o.position_tol**2
                                        + math.sin(m[f"e_o_{arm}"] / 2) ** 2
                                        / math.sin(o.orientation_tol / 2) ** 2)
    assert m["F"] == pytest.approx(expected, rel=1e-9)
    assert p.n_con == problem("dual_arm_reach").n_con - 4  # no task rows


@pytest.mark.parametrize("name, extra", [("dual_arm_reach", 0), ("dual_arm_capture", 0),
                                         ("dual_arm_reactionless", 1)])
def test_nlp_view_matches_evaluate(rng, name, extra):
    """f is the objective in (1°)² or s; g is evaluate's G, without the velocity and
    acceleration rows where t_f (then not an NLP variable) is only their slack."""
    import casadi as ca

    p = problem(name)
    nlp = p.nlp()
    assert nlp.z.numel() == p.n_var + extra
    fg = ca.Function("fg", [nlp.z, nlp.p], [nlp.f, nlp.g])
    x = random_points(p, 1, rng)[0]
    z = nlp.to_z(x, p.execution_time(x))
    f, g = (np.array(v).ravel() for v in fg(z, nlp.p_value))
    F, G = p.evaluate(x)
    scale = {"phi_int": math.radians(1.0) ** 2, "tf": 1.0}[p.scenario.objective]
    assert f[0] == pytest.approx(F[0] / scale, rel=1e-9)
    np.testing.assert_allclose(g, G[0, :g.size], rtol=1e-9, atol=1e-9)
    assert (g.size < G.shape[1]) == (name == "dual_arm_reach")
    assert G[0, g.size:].max(initial=-1.0) <= 1e-12  # the rows left out hold by the rule
    np.testing.assert_array_equal(nlp.from_z(z), x)
    assert len(nlp.lbz) == len(nlp.ubz) == nlp.z.numel()


def test_capture_goal_moves_with_the_target():
    p = problem("dual_arm_capture")
    (p0, r0, v0), _ = p.goal_frames(0.0)
    (p1, r1, v1), _ = p.goal_frames(45.0)
    np.testing.assert_allclose(p0, [3.0, 0.3, 0.0], atol=1e-15)
    np.testing.assert_allclose(p1, [3.0, 0.0, 0.3], atol=1e-15)  # 90° about x
    np.testing.assert_allclose(np.linalg.norm(v1), math.radians(2.0) * 0.3, rtol=1e-12)
    np.testing.assert_allclose(r0[:, 2], [1.0, 0.0, 0.0], atol=1e-15)  # z into the target


def test_from_functions():
    p = problems.from_functions(lambda X: (X**2).sum(axis=1),
                                lambda X: np.column_stack([1 - X[:, 0], X[:, 1] - 2]),
                                [-5, -5], [5, 5])
    F, G = p.evaluate([[1.0, 2.0], [3.0, 0.0]])
    np.testing.assert_array_equal(F, [5.0, 9.0])
    np.testing.assert_array_equal(G, [[0.0, 0.0], [-2.0, -2.0]])
    assert p.n_con == 2 and p.n_var == 2
    bad = problems.from_functions(lambda X: X, None, [0, 0], [1, 1])
    with pytest.raises(ValueError, match="objective must map"):
        bad.evaluate([[0.5, 0.5]])
    with pytest.raises(ValueError, match="lower must be below upper"):
        problems.from_functions(lambda X: X[:, 0], None, [0, 1], [1, 1])


def test_bad_input():
    with pytest.raises(ValueError, match="valid scenarios.*dual_arm_reach"):
        problems.get("dual_arm_grab")
    with pytest.raises(ValueError, match="valid options.*position_tol"):
        problems.get("planar_reach", positon_tol=1e-3)
    cases = [
        ({"position_tol": -1e-3}, "position_tol.*-0.001"),
        ({"orientation_tol": float("nan")}, "orientation_tol.*nan"),
        ({"degree": 4}, "degree.*4"),
        ({"steps": 0}, "steps.*0"),
        ({"check_times": 1}, "check_times"),
        ({"formulation": "soft"}, "formulation.*soft"),
        ({"base": "flying"}, "base.*flying"),
        ({"tf_mode": "fixed"}, "tf is required"),
        ({"tf": -3.0, "tf_mode": "fixed"}, "tf.*-3.0"),
        ({"d_safe": float("inf")}, "d_safe"),
        ({"tf_bounds": (5.0, 2.0)}, "tf_bounds"),
    ]
    for options, message in cases:
        with pytest.raises(ValueError, match=message):
            problems.get("planar_reach", **options)
    p = problem("planar_reach")
    with pytest.raises(ValueError, match=r"X must have shape \(m, 4\).*\(3, 5\)"):
        p.evaluate(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="X must be finite.*nan"):
        p.evaluate([[0.1, np.nan, 0.2, 0.3]])
    with pytest.raises(ValueError, match="x must have shape"):
        p.metrics(np.zeros(3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p.evaluate(p.lower)  # a single point is a batch of one
    F, G = p.evaluate(np.zeros((0, 4)))  # an empty batch
    assert F.shape == (0,) and G.shape == (0, p.n_con)
