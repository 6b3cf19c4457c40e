"""The CasADi free-floating model against Pinocchio on random configurations (model §1)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import model, robot

ROBOTS = ["dasr7", "single_arm", "planar2", "panda_pair", "kinova"]  # the last two: real URDFs
N_CONFIGS = 50


def configurations(name: str, rng: np.random.Generator) -> np.ndarray:
    r = robot(name)
    return rng.uniform(r.lower, r.upper, size=(N_CONFIGS, r.n_joints))


def random_quat(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


@pytest.mark.parametrize("name", ROBOTS)
def test_link_frames_coms_and_system_com(name, rng):
    r, m = robot(name), model(name)
    data = r.model.createData()
    for theta in configurations(name, rng):
        q = r.configuration(theta)
        pin.forwardKinematics(r.model, data, q)
        rot, pos = (np.array(a) for a in m.joint_poses(theta))
        coms = np.array(m.link_coms(theta))
        for j in range(r.n_joints):
            frame = data.oMi[j + 2]
            np.testing.assert_allclose(rot[:, 3 * j:3 * j + 3], frame.rotation, atol=1e-10)
            np.testing.assert_allclose(pos[:, j], frame.translation, atol=1e-10)
        for i in range(1, r.model.njoints):
            expected = data.oMi[i].act(r.model.inertias[i].lever)
            np.testing.assert_allclose(coms[:, i - 1], expected, atol=1e-10)
        np.testing.assert_allclose(np.array(m.system_com(theta)).ravel(),
                                   pin.centerOfMass(r.model, data, q), atol=1e-10)


@pytest.mark.parametrize("name", ROBOTS)
def test_centroidal_map_and_locked_inertia(name, rng):
    r, m = robot(name), model(name)
    data = r.model.createData()
    for theta in configurations(name, rng):
        a_g = pin.computeCentroidalMap(r.model, data, r.configuration(theta))
        np.testing.assert_allclose(np.array(m.centroidal_map(theta)), a_g, atol=1e-10)
        # Ĩ is the angular block for the base rotation, H̃ the joint block (base at identity).
        np.testing.assert_allclose(np.array(m.locked_inertia(theta)), a_g[3:, 3:6], atol=1e-10)
        np.testing.assert_allclose(np.array(m.coupling(theta)), a_g[3:, 6:], atol=1e-10)


@pytest.mark.parametrize("name", ROBOTS)
def test_model_base_twist_gives_zero_momentum_at_any_base_pose(name, rng):
    r, m = robot(name), model(name)
    data = r.model.createData()
    for theta in configurations(name, rng):
        rate = rng.normal(size=r.n_joints)
        v = np.concatenate([np.array(m.base_twist(theta, rate)).ravel(), rate])
        q = r.configuration(theta, random_quat(rng), rng.normal(size=3))
        h = pin.computeCentroidalMomentum(r.model, data, q, v).vector
        # relative to the momentum the joint motion alone would carry
        alone = pin.computeCentroidalMomentum(
            r.model, data, q, np.concatenate([np.zeros(6), rate])).vector
        assert np.linalg.norm(h) <= 1e-9 * np.linalg.norm(alone)


@pytest.mark.parametrize("name", ROBOTS)
def test_generalized_jacobian_gives_pinocchio_ee_velocity(name, rng):
    r, m = robot(name), model(name)
    data = r.model.createData()
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for theta in configurations(name, rng)[:20]:
        rate = rng.normal(size=r.n_joints)
        v = np.concatenate([np.array(m.base_twist(theta, rate)).ravel(), rate])
        q = r.configuration(theta)  # base at identity: Σ_I = Σ_b at this instant
        pin.forwardKinematics(r.model, data, q, v)
        pin.updateFramePlacements(r.model, data)
        j_g = np.array(m.generalized_jacobian(theta))
        for a, arm in enumerate(r.arms):
            twist = pin.getFrameVelocity(r.model, data, arm.ee_frame, frame).vector
            np.testing.assert_allclose(j_g[6 * a:6 * a + 6] @ rate, twist, atol=1e-10)


@pytest.mark.parametrize("name", ROBOTS)
def test_fixed_base_mode_is_fixed_base_kinematics(name, rng):
    r, fixed = robot(name), model(name, "fixed")
    data = r.model.createData()
    for theta in configurations(name, rng)[:20]:
        rate = rng.normal(size=r.n_joints)
        assert np.all(np.array(fixed.base_twist(theta, rate)) == 0.0)
        q = r.configuration(theta)
        pin.computeJointJacobians(r.model, data, q)
        pin.updateFramePlacements(r.model, data)
        pos, rot = (np.array(a) for a in fixed.ee_poses(theta))
        j_g = np.array(fixed.generalized_jacobian(theta))
        for a, arm in enumerate(r.arms):
            np.testing.assert_allclose(pos[:, a], data.oMf[arm.ee_frame].translation, atol=1e-10)
            np.testing.assert_allclose(rot[:, 3 * a:3 * a + 3], data.oMf[arm.ee_frame].rotation,
                                       atol=1e-10)
            jac = pin.getFrameJacobian(r.model, data, arm.ee_frame,
                                       pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(j_g[6 * a:6 * a + 6], jac[:, 6:], atol=1e-10)


def test_floating_base_moves_when_arms_move(rng):
    theta = configurations("dasr7", rng)[0]
    omega = np.array(model("dasr7").base_omega(theta, np.ones(14))).ravel()
    assert np.linalg.norm(omega) > 1e-3
