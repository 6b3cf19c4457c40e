"""The compiled rollout (model §3, §1) against Pinocchio, finite differences and its own VM."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import bezier, large_motion, model, robot, rollout, theta0
from scipy.integrate import solve_ivp

import problems.options
from trajopt import pinocchio_reference as ref
from trajopt.rollout import NODES, Rollout

APPROXIMATION = 2e-4  # rad: the approximate rollout of IPOPT's Hessian on large motions


def rotation_angle(q1: np.ndarray, q2: np.ndarray) -> float:
    rel = ref.quat_multiply(q1 * [1, -1, -1, -1], q2)
    return 2.0 * np.arctan2(np.linalg.norm(rel[1:]), abs(rel[0]))


def test_compiled_equals_vm_and_batched_equals_one_by_one(rng):
    ro = rollout("dasr7")
    p = np.stack([large_motion("dasr7", rng) for _ in range(6)])
    batch = ro.evaluate(p)
    vm = ro.evaluate(p, compiled=False)
    for key in batch:
        np.testing.assert_allclose(batch[key], vm[key], atol=1e-12, rtol=0)
        for i in range(len(p)):
            np.testing.assert_array_equal(ro.evaluate(p[i:i + 1])[key][0], batch[key][i])


@pytest.mark.parametrize("name", ["dasr7", "single_arm", "planar2"])
def test_rollout_equals_a_pinocchio_loop(name, rng):
    ro = rollout(name, steps=12)
    p = large_motion(name, rng)
    ends = slice(0, None, NODES + 1)  # the step ends among the samples
    out = {k: v[0, ends] for k, v in ro.evaluate(p[None], compiled=False).items()}
    loop = ref.rollout_loop(robot(name), p, ro.steps)
    np.testing.assert_allclose(out["quat"], loop["quat"], atol=1e-12)
    np.testing.assert_allclose(out["base_pos"], loop["base_pos"], atol=1e-12)
    np.testing.assert_allclose(out["ee_pos"].reshape(loop["ee_pos"].shape), loop["ee_pos"],
                               atol=1e-12)
    np.testing.assert_allclose(out["ee_rot"].reshape(loop["ee_rot"].shape), loop["ee_rot"],
                               atol=1e-12)
    assert rotation_angle(loop["quat"][0], loop["quat"][-1]) > 1e-3


def test_trajectory_rates_are_physical(rng):
    r, ro, bz = robot("dasr7"), rollout("dasr7"), bezier("dasr7")
    p = large_motion("dasr7", rng)
    tf = float(bz.tf_rule(p))
    traj = ro.trajectory(p, tf)
    assert traj.t[-1] == pytest.approx(tf)
    for k in (10, 25, 39, 63):
        theta, vel, acc = (a[0] for a in bz.sample(p, tf, traj.t[k:k + 1] / tf))
        np.testing.assert_allclose(traj.theta[k], theta, atol=1e-14)
        np.testing.assert_allclose(traj.theta_dot[k], vel, atol=1e-14)
        np.testing.assert_allclose(traj.theta_ddot[k], acc, atol=1e-14)
        np.testing.assert_allclose(traj.base_omega[k],
                                   ref.zero_momentum_twist(r, theta, vel)[3:], atol=1e-12)
    angle = traj.attitude_angle()
    assert angle[0] == 0.0 and angle[-1] == pytest.approx(
        rotation_angle(traj.base_quat[0], traj.base_quat[-1]), abs=1e-14)


def final_quat(p: np.ndarray, steps: int) -> np.ndarray:
    return np.array(Rollout(model("dasr7"), 7, steps).function(p)[2][:, -1]).ravel()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_error_falls_at_sixth_order_or_faster(seed):
    """6th-order Magnus steps on gaps of the step's length over ten, from the degree-8
    interpolant of ω (its error O(h⁹)): the fitted order is 6 or more."""
    p = large_motion("dasr7", np.random.default_rng(seed), swing_deg=90.0)
    reference = final_quat(p, 60)
    steps = np.array([2, 3, 4, 6])
    errors = [rotation_angle(final_quat(p, int(n)), reference) for n in steps]
    slope = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert -10.0 < slope < -5.5 and min(errors) > 1e-14, (errors, slope)


@pytest.mark.parametrize("seed", [4, 5, 6])
def test_default_steps_reach_the_attitude_to_1e_8_rad(seed):
    """Default N against an independent solve_ivp (rtol 1e-12) of q̇ = ½ q ⊗ (0, ω) with ω
    from Pinocchio's centroidal map, and against the same scheme at 60 steps."""
    r, bz, ro = robot("dasr7"), bezier("dasr7"), rollout("dasr7")
    assert ro.steps == problems.options.Options().steps
    p = large_motion("dasr7", np.random.default_rng(seed), swing_deg=80.0)
    swing = np.rad2deg(np.abs(p[:, -1] - p[:, 0]))
    assert swing[:7].max() >= 60.0 and swing[7:].max() >= 60.0
    tf = float(bz.tf_rule(p))
    exact = ref.replay_kinematics(r, bz.motion(p, tf), tf, rtol=1e-12, atol=1e-14)
    converged = final_quat(p, 60)
    assert rotation_angle(converged, exact) < 1e-11
    final = ro.trajectory(p, tf).base_quat[-1]
    assert rotation_angle(final, exact) < 1e-8
    assert rotation_angle(final, converged) < 1e-8
    assert rotation_angle(exact, np.array([1.0, 0, 0, 0])) > np.deg2rad(5.0)  # a large turn


def test_default_steps_reach_the_attitude_to_1e_8_rad_on_random_points_of_the_box():
    """Uniform points of dual_arm_reach's box (joint paths that reverse several times)
    against solve_ivp with Pinocchio's twists, as in the test above."""
    problem = problems.get("dual_arm_reach", compiled=False)
    r, bz, ro = robot("dasr7"), problem.transcription.bezier, problem.transcription.rollout_model
    points = np.random.default_rng(11).uniform(problem.lower, problem.upper, (6, problem.n_var))
    turns = []
    for x in points:
        p = bz.control_points(x)
        tf = float(bz.tf_rule(p))
        exact = ref.replay_kinematics(r, bz.motion(p, tf), tf, rtol=1e-12, atol=1e-14)
        assert rotation_angle(ro.trajectory(p, tf).base_quat[-1], exact) < 1e-8
        turns.append(rotation_angle(exact, np.array([1.0, 0, 0, 0])))
    assert max(turns) > np.deg2rad(5.0)


def test_samples_inside_the_steps_follow_the_exact_attitude(rng):
    """The quaternions at every sample (the step ends and the nodes inside) against
    solve_ivp at those times; the approximation of IPOPT's Hessian near them."""
    r, bz, ro = robot("dasr7"), bezier("dasr7"), rollout("dasr7")
    p = large_motion("dasr7", rng, swing_deg=80.0)
    tf = float(bz.tf_rule(p))
    traj = ro.trajectory(p, tf)
    motion = bz.motion(p, tf)

    def rhs(t: float, q: np.ndarray) -> np.ndarray:
        th, thd, _ = motion(t)
        return 0.5 * ref.quat_multiply(q, np.concatenate([[0.0], ref.zero_momentum_twist(
            r, th, thd)[3:]]))

    sol = solve_ivp(rhs, (0.0, tf), [1.0, 0, 0, 0], method="DOP853", rtol=1e-12, atol=1e-14,
                    t_eval=traj.t)
    errors = np.array([rotation_angle(a, b) for a, b in zip(traj.base_quat, sol.y.T,
                                                            strict=True)])
    assert errors.max() < 1e-8
    assert traj.attitude_angle().max() > np.deg2rad(5.0)
    sym = ca.MX.sym("P", *p.shape)
    approximate = ca.Function("approximate", [sym], [ro.approximate_attitude(sym)["quat"]])
    near = np.array([rotation_angle(a, b) for a, b in zip(np.array(approximate(p)).T, sol.y.T,
                                                          strict=True)])
    assert 1e-9 < near.max() < APPROXIMATION


def test_fixed_base_rollout_is_fixed_base_fk(rng):
    r, ro = robot("dasr7"), rollout("dasr7", "fixed", steps=5)
    fixed = model("dasr7", "fixed")
    p = large_motion("dasr7", rng)
    out = {k: v[0] for k, v in ro.evaluate(p[None]).items()}
    np.testing.assert_array_equal(out["quat"], np.tile([1.0, 0, 0, 0], (len(ro.tau), 1)))
    np.testing.assert_array_equal(out["base_pos"], 0.0)
    for k in range(len(ro.tau)):
        pos, _ = ref.ee_poses(r, out["theta"][k], np.array([1.0, 0, 0, 0]), np.zeros(3))
        np.testing.assert_allclose(out["ee_pos"][k].reshape(-1, 3), pos, atol=1e-12)
        np.testing.assert_allclose(out["ee_pos"][k].reshape(-1, 3),
                                   np.array(fixed.ee_poses(out["theta"][k])[0]).T, atol=1e-12)


def test_planar_closed_joint_loop_leaves_a_net_base_rotation():
    """Non-holonomy: a closed loop in joint space turns the base; the replay agrees."""
    r = robot("planar2")
    bz = bezier("planar2", degree=7)
    th0 = theta0("planar2")
    p = np.tile(th0[:, None], (1, 8))
    p[0, 3], p[1, 4] = th0[0] + 1.2, th0[1] + 1.2  # out along joint 1, back along joint 2
    p[0, 4], p[1, 3] = th0[0] + 1.2, th0[1] - 0.6
    assert np.array_equal(p[:, -1], th0)
    tf = float(bz.tf_rule(p))
    traj = rollout("planar2", steps=50).trajectory(p, tf)
    net = traj.base_quat[-1]
    assert np.allclose(traj.theta[-1], th0, atol=1e-14)
    angle = rotation_angle(traj.base_quat[0], net)
    assert angle > 5e-3  # 0.48 deg for this loop

    def motion(t: float):
        return tuple(a[0] for a in bz.sample(p, tf, np.array([t / tf])))

    replay = ref.replay_kinematics(r, motion, tf)
    assert rotation_angle(net, replay) < 1e-8
    # about z only: the motion is planar
    np.testing.assert_allclose(net[1:3], 0.0, atol=1e-14)


def test_rollout_derivatives_match_finite_differences(rng):
    ro = rollout("dasr7", steps=6)
    p = large_motion("dasr7", rng)
    sym = ca.MX.sym("P", *p.shape)
    out = ro.function(sym)
    target = ca.vertcat(out[2][:, -1], ca.vec(out[5][:, -1]))  # final quaternion and ee positions
    jac = ca.Function("final_jacobian", [sym], [ca.jacobian(target, ca.vec(sym)), target])
    exact, value = (np.array(a) for a in jac(p))
    h = 1e-6
    for col in rng.choice(p.size, size=12, replace=False):
        step = np.zeros(p.size)
        step[col] = h
        plus = np.array(jac(p + step.reshape(p.shape, order="F"))[1])
        minus = np.array(jac(p - step.reshape(p.shape, order="F"))[1])
        np.testing.assert_allclose(exact[:, col:col + 1], (plus - minus) / (2 * h),
                                   rtol=1e-5, atol=1e-8)
    assert value.shape == (10, 1)


def test_bad_rollout_inputs():
    with pytest.raises(ValueError, match="steps"):
        Rollout(model("planar2"), 7, 0)
    with pytest.raises(ValueError, match="steps"):
        Rollout(model("planar2"), 7, 2.5)
