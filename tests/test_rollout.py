"""The compiled rollout (SPEC §3, §1) against Pinocchio, finite differences and its own VM."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from conftest import bezier, large_motion, model, robot, rollout, theta0

from trajopt import pinocchio_reference as ref
from trajopt.rollout import Rollout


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
    ro = rollout(name, steps=40)
    p = large_motion(name, rng)
    out = {k: v[0] for k, v in ro.evaluate(p[None], compiled=False).items()}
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
    for k in (10, 25, 40):
        theta, vel, acc = (a[0] for a in bz.sample(p, tf, traj.t[k:k + 1] / tf))
        np.testing.assert_allclose(traj.theta[k], theta, atol=1e-14)
        np.testing.assert_allclose(traj.theta_dot[k], vel, atol=1e-14)
        np.testing.assert_allclose(traj.theta_ddot[k], acc, atol=1e-14)
        np.testing.assert_allclose(traj.base_omega[k],
                                   ref.zero_momentum_twist(r, theta, vel)[3:], atol=1e-12)
    angle = traj.attitude_angle()
    assert angle[0] == 0.0 and angle[-1] == pytest.approx(
        rotation_angle(traj.base_quat[0], traj.base_quat[-1]), abs=1e-14)


def test_rk4_error_falls_at_fourth_order(rng):
    m = model("dasr7")
    p = large_motion("dasr7", rng, swing_deg=90.0)
    reference = Rollout(m, 7, 2048).function(p)[2][:, -1]
    steps = np.array([6, 12, 24, 48])
    errors = [rotation_angle(np.array(Rollout(m, 7, int(n)).function(p)[2][:, -1]).ravel(),
                             np.array(reference).ravel()) for n in steps]
    slope = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert -4.4 < slope < -3.6, (errors, slope)


def test_fixed_base_rollout_is_fixed_base_fk(rng):
    r, ro = robot("dasr7"), rollout("dasr7", "fixed", steps=20)
    fixed = model("dasr7", "fixed")
    p = large_motion("dasr7", rng)
    out = {k: v[0] for k, v in ro.evaluate(p[None]).items()}
    np.testing.assert_array_equal(out["quat"], np.tile([1.0, 0, 0, 0], (21, 1)))
    np.testing.assert_array_equal(out["base_pos"], 0.0)
    for k in range(21):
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
    traj = rollout("planar2", steps=200).trajectory(p, tf)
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
    ro = rollout("dasr7", steps=20)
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
