"""Free-floating torques replayed through Pinocchio's forward dynamics (seed Eq. 2, model §1)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import bezier, large_motion, robot, rollout, theta0
from test_rollout import rotation_angle

from trajopt import pinocchio_reference as ref
from trajopt.dynamics import joint_torques


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_torques_drive_forward_dynamics_along_the_rollout(seed):
    r, bz, ro = robot("dasr7"), bezier("dasr7"), rollout("dasr7")
    p = large_motion("dasr7", np.random.default_rng(seed), swing_deg=80.0)
    swing = np.rad2deg(np.abs(p[:, -1] - p[:, 0]))
    assert swing[:7].max() >= 60.0 and swing[7:].max() >= 60.0
    tf = float(bz.tf_rule(p))
    traj = ro.trajectory(p, tf)
    final = ref.replay_dynamics(r, bz.motion(p, tf), tf, theta0("dasr7"))
    assert rotation_angle(final["base_quat"], traj.base_quat[-1]) <= 1e-5
    assert np.abs(final["ee_pos"] - traj.ee_pos[-1]).max() <= 1e-5
    assert np.abs(final["theta"] - traj.theta[-1]).max() <= 1e-6
    assert traj.attitude_angle()[-1] > np.deg2rad(0.5)  # the base really turned


def test_fixed_base_planar_torques_match_the_closed_form(rng):
    """Two-link planar arm with uniform rods: the textbook M(θ)θ̈ + C(θ, θ̇)θ̇ (base held)."""
    r = robot("planar2")
    m, length = 10.0, 1.0
    lc, inertia = length / 2, m * length**2 / 12
    theta = rng.uniform(-2, 2, size=(20, 2))
    vel, acc = rng.normal(size=(20, 2)), rng.normal(size=(20, 2))
    tau = joint_torques(r, theta, vel, acc, base="fixed")
    for (_, t2), (v1, v2), a, t in zip(theta, vel, acc, tau, strict=True):
        c2, s2 = np.cos(t2), np.sin(t2)
        m11 = 2 * inertia + m * lc**2 + m * (length**2 + lc**2 + 2 * length * lc * c2)
        m12 = inertia + m * (lc**2 + length * lc * c2)
        m22 = inertia + m * lc**2
        hh = m * length * lc * s2
        expected = np.array([m11 * a[0] + m12 * a[1] - hh * (2 * v1 * v2 + v2**2),
                             m12 * a[0] + m22 * a[1] + hh * v1**2])
        np.testing.assert_allclose(t, expected, atol=1e-10)


def test_free_floating_torques_differ_from_fixed_base(rng):
    r = robot("dasr7")
    theta = rng.uniform(r.lower, r.upper, size=(3, 14)) * 0.5
    vel, acc = rng.normal(size=(3, 14)) * 0.05, rng.normal(size=(3, 14)) * 0.01
    free = joint_torques(r, theta, vel, acc)
    fixed = joint_torques(r, theta, vel, acc, base="fixed")
    assert np.abs(free - fixed).max() > 1e-3 * np.abs(fixed).max()
