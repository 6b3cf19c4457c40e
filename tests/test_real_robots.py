"""Robots from real URDFs (example-robot-data): locked joints, continuous joints, mounting.

Each derived model is checked against Pinocchio on the unmodified URDF: the same frames at the
same joint angles.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from problems.robots import MOUNT_RPY, PANDA_FINGERS, SPACECRAFT, example_robot_data, load
from trajopt.mount import Base, Mount, mount_arms
from trajopt.robot import Robot

PANDA = example_robot_data("panda_description/urdf/panda.urdf")
KINOVA = example_robot_data("kinova_description/robots/kinova.urdf")


def original(urdf) -> tuple[pin.Model, pin.Data]:
    model = pin.buildModelFromUrdf(str(urdf))  # fixed root: the arm on its own
    return model, model.createData()


def frame_pose(model: pin.Model, data: pin.Data, q: np.ndarray, frame: str) -> pin.SE3:
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(frame)]


def test_unlocked_prismatic_joint_is_named_with_the_remedy():
    with pytest.raises(ValueError, match=r"'panda_finger_joint1' is prismatic.*locked_joints"):
        Robot(PANDA, ["panda_hand_tcp"], 0.1)


def test_unknown_locked_joint_lists_the_joints():
    with pytest.raises(ValueError, match=r"unknown joint\(s\) \['gripper'\].*'panda_joint1'"):
        Robot(PANDA, ["panda_hand_tcp"], 0.1, locked_joints=["gripper", *PANDA_FINGERS])


def test_missing_end_effector_frame_lists_the_frames():
    with pytest.raises(ValueError, match=r"no end-effector frame 'hand'.*'panda_hand_tcp'"):
        Robot(PANDA, ["hand"], 0.1, locked_joints=PANDA_FINGERS)


def test_bad_keywords_name_the_field():
    for kwargs, field in (({"continuous_range": -1.0}, "continuous_range"),
                          ({"vel_limit": [1.0, 2.0]}, "vel_limit"),
                          ({"arm_names": ["a", "b"]}, "arm_names"),
                          ({"locked_joints": "panda_finger_joint1"}, "locked_joints")):
        with pytest.raises(ValueError, match=field):
            Robot(PANDA, ["panda_hand_tcp"], 0.1, **{"locked_joints": PANDA_FINGERS, **kwargs})


def test_locked_panda_is_the_arm_with_its_fingers_held(rng):
    r = Robot(PANDA, ["panda_hand_tcp"], 0.1, locked_joints={"panda_finger_joint1": 0.03,
                                                            "panda_finger_joint2": 0.01})
    assert r.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    model, data = original(PANDA)
    assert r.total_mass == pytest.approx(sum(i.mass for i in model.inertias))
    np.testing.assert_allclose(r.upper, model.upperPositionLimit[:7])
    for theta in rng.uniform(r.lower, r.upper, size=(10, 7)):
        q = np.concatenate([theta, [0.03, 0.01]])
        mine = frame_pose(r.model, r.data, r.configuration(theta), "panda_leftfinger")
        ref = frame_pose(model, data, q, "panda_leftfinger")
        np.testing.assert_allclose(mine.homogeneous, ref.homogeneous, atol=1e-12)


def test_continuous_joints_move_as_revolute_joints_in_the_documented_range(rng):
    r = Robot(KINOVA, ["j2s6s200_end_effector"], 0.1, arm_names=["arm"])
    model, data = original(KINOVA)
    continuous = [i - 1 for i in range(1, model.njoints)
                  if model.joints[i].shortname().startswith("JointModelRUB")]
    assert continuous == [0, 3, 5]  # joints 1, 4 and 6
    np.testing.assert_allclose(r.upper[continuous], math.pi)
    np.testing.assert_allclose(r.lower[continuous], -math.pi)
    wide = Robot(KINOVA, ["j2s6s200_end_effector"], 0.1, continuous_range=2 * math.pi)
    np.testing.assert_allclose(wide.upper[continuous], 2 * math.pi)
    for theta in rng.uniform(r.lower, r.upper, size=(10, 6)):
        q = []  # Pinocchio's continuous joints take (cos θ, sin θ)
        for j, value in enumerate(theta):
            q += [math.cos(value), math.sin(value)] if j in continuous else [value]
        ref = frame_pose(model, data, np.array(q), "j2s6s200_end_effector")
        mine = frame_pose(r.model, r.data, r.configuration(theta), "j2s6s200_end_effector")
        np.testing.assert_allclose(mine.homogeneous, ref.homogeneous, atol=1e-12)


def test_mounted_pair_is_the_mount_times_each_arm(rng):
    pair = load("panda_pair")
    assert [a.name for a in pair.arms] == ["a", "b"] and pair.n_joints == 14
    model, data = original(PANDA)
    panda_mass = sum(i.mass for i in model.inertias)
    assert pair.total_mass == pytest.approx(SPACECRAFT.mass + 2 * panda_mass)
    mounts = {"a": pin.SE3(pin.rpy.rpyToMatrix(*MOUNT_RPY), np.array([0.4, 0.3, 0.0])),
              "b": pin.SE3(pin.rpy.rpyToMatrix(*MOUNT_RPY), np.array([0.4, -0.3, 0.0]))}
    for theta in rng.uniform(pair.lower, pair.upper, size=(10, 14)):
        pin.framesForwardKinematics(pair.model, pair.data, pair.configuration(theta))
        for a, arm in enumerate(pair.arms):
            q = np.concatenate([theta[7 * a:7 * a + 7], [0.0, 0.0]])
            ref = mounts[arm.name] * frame_pose(model, data, q, "panda_hand_tcp")
            np.testing.assert_allclose(pair.data.oMf[arm.ee_frame].homogeneous,
                                       ref.homogeneous, atol=1e-12)


def test_mounting_rejects_bad_bases_and_mounts(tmp_path):
    good = Mount(PANDA, "a_")
    cases = ((Base(-1.0, (1, 1, 1)), [good], "Base.mass"),
             (Base(1.0, (1, -1, 1)), [good], "positive definite"),
             (Base(1.0, [[1, 2, 0], [0, 1, 0], [0, 0, 1]]), [good], "symmetric"),
             (SPACECRAFT, [], "at least one"),
             (SPACECRAFT, [good, Mount(PANDA, "a_")], "distinct"),
             (SPACECRAFT, [Mount(PANDA, "a_", xyz=(0, 0))], "xyz"),
             (SPACECRAFT, [Mount(tmp_path / "none.urdf", "a_")], "none.urdf"))
    for base, mounts, message in cases:
        with pytest.raises(ValueError, match=message):
            mount_arms(base, mounts, tmp_path / "out.urdf")
    assert not (tmp_path / "out.urdf").exists()
