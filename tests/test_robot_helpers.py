"""Helpers for one's own robot, on real URDFs (example-robot-data): listing a URDF's joints with
a lock list, planning named joints, the warning for a joint of no arm, forward kinematics to a
Pose, the reach check of a Pose goal, and the preview of a task."""

from __future__ import annotations

import re
import warnings

import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin
import pytest

import problems
from experiments.cli import main
from experiments.preview import preview_config
from problems.define import UnreachableGoalWarning
from problems.robots import example_robot_data, load
from trajopt.pose import Pose
from trajopt.robot import Robot, UnassignedJointWarning
from trajopt.survey import survey

TALOS = example_robot_data("talos_data/robots/talos_reduced.urdf")
HANDS = ["gripper_left_base_link", "gripper_right_base_link"]
ARMS = [f"arm_{side}_{i}_joint" for side in ("left", "right") for i in range(1, 8)]
LEGS = [f"leg_{side}_{i}_joint" for side in ("left", "right") for i in range(1, 7)]


def test_survey_of_talos_locks_head_grippers_and_legs_and_finds_the_shared_torso():
    s = survey(TALOS, HANDS)
    assert s.root == "base_link"
    assert set(s.suggested_locks) == {"head_1_joint", "head_2_joint", "gripper_left_joint",
                                      "gripper_right_joint", *LEGS}
    assert set(s.arm_joints) == {"torso_1_joint", "torso_2_joint", *ARMS}
    assert s.shared_joints == ("torso_1_joint", "torso_2_joint")
    assert {"left_sole_link", "gripper_left_fingertip_1_link"} <= set(s.leaves)
    model = pin.buildModelFromUrdf(str(TALOS))  # Pinocchio's reading of the limits
    for joint in s.joints:
        if joint.type == "revolute":
            i = model.joints[model.getJointId(joint.name)].idx_q
            assert (joint.lower, joint.upper) == (model.lowerPositionLimit[i],
                                                  model.upperPositionLimit[i]), joint.name
    robot = Robot(TALOS, HANDS, 0.1, locked_joints=list(s.suggested_locks), strict=True)
    assert set(robot.joint_names) == set(s.arm_joints)
    with pytest.raises(ValueError, match=r"no link\(s\) \['hand'\]"):
        survey(TALOS, ["hand"])


def test_trajopt_robot_lists_joints_and_the_lock_list(capsys):
    assert main(["robot", str(TALOS), "--ee", HANDS[0], "--ee", HANDS[1]]) == 0
    out = capsys.readouterr().out
    assert "root link (base, Σ_b): base_link" in out
    assert "suggested locked_joints: ['head_1_joint'" in out
    assert "joints on more than one arm: ['torso_1_joint', 'torso_2_joint']" in out
    assert main(["robot", "no_such.urdf"]) == 2


def test_joints_plans_the_named_joints_and_locks_the_rest():
    named = Robot(TALOS, HANDS, 0.1, joints=ARMS)
    assert set(named.joint_names) == set(ARMS)
    locked = Robot(TALOS, HANDS, 0.1, locked_joints=survey(TALOS, HANDS).suggested_locks
                   + ("torso_1_joint", "torso_2_joint"))
    assert named.joint_names == locked.joint_names
    theta = np.linspace(-0.5, 0.5, len(ARMS))
    for a, b in zip(named.ee_poses(theta), locked.ee_poses(theta), strict=True):
        np.testing.assert_array_equal(a.position, b.position)
    with pytest.raises(ValueError, match=r"joints names unknown joint\(s\) \['elbow'\]"):
        Robot(TALOS, HANDS, 0.1, joints=["elbow"])
    with pytest.raises(ValueError, match="both in joints and in locked_joints"):
        Robot(TALOS, HANDS, 0.1, joints=ARMS, locked_joints=["arm_left_1_joint"])


def test_a_joint_of_no_arm_is_warned_about_or_an_error_when_strict():
    head_and_grippers = ["head_1_joint", "head_2_joint", "gripper_left_joint",
                         "gripper_right_joint"]
    with pytest.warns(UnassignedJointWarning, match=r"\['leg_left_1_joint'.*belong to no arm"):
        Robot(TALOS, HANDS, 0.1, locked_joints=head_and_grippers)
    with pytest.raises(ValueError, match="leg_right_6_joint.*belong to no arm"):
        Robot(TALOS, HANDS, 0.1, locked_joints=head_and_grippers, strict=True)


def test_ee_poses_are_pinocchios_fixed_base_frames(rng):
    robot = load("panda_pair")
    model = pin.buildModelFromUrdf(str(robot.urdf))  # fixed root, fingers free (held at 0)
    data = model.createData()
    for theta in rng.uniform(robot.lower, robot.upper, size=(5, robot.n_joints)):
        q = pin.neutral(model)
        for name, value in zip(robot.joint_names, theta, strict=True):
            q[model.joints[model.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(model, data, q)
        for pose, frame in zip(robot.ee_poses(theta), ["a_panda_hand_tcp", "b_panda_hand_tcp"],
                               strict=True):
            ref = data.oMf[model.getFrameId(frame)]
            np.testing.assert_allclose(pose.position, ref.translation, atol=1e-12)
            np.testing.assert_allclose(pose.rotation, ref.rotation, atol=1e-12)
    with pytest.raises(ValueError, match="theta must be 14 finite joint angles"):
        robot.ee_poses(np.zeros(7))


def test_an_unreachable_pose_is_reported_before_a_solve_naming_the_arm_and_the_miss():
    robot = load("panda_pair")
    ready = np.array([0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398] * 2)
    star = ready + np.radians([10, 5, -5, 10, 5, -5, 10] * 2)
    goals = robot.ee_poses(star)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # reachable goals: no warning
        problems.define(robot, ready, goals)
    far = [goals[0], Pose(goals[1].position + [0.0, -2.0, 0.0], goals[1].rotation)]
    with pytest.warns(UnreachableGoalWarning) as caught:
        p = problems.define(robot, ready, far)
    message = str(caught[0].message)
    assert "arm a" not in message
    miss = float(re.search(r"arm b: the fixed-base IK misses its goal by ([\d.]+) mm",
                           message).group(1))
    reached = robot.ee_poses(p.fixed_base_ik()[0])[1].position
    assert miss == pytest.approx(1e3 * np.linalg.norm(reached - far[1].position), abs=0.05)
    assert miss > 1000  # 2 m beyond a hand that reaches under 1 m


def test_preview_draws_each_task_of_a_config_before_any_solve(tmp_path):
    paths = preview_config("panda-pair", tmp_path)
    assert [p.name for p in paths] == ["panda_pair_reach.png"]
    image = plt.imread(paths[0])
    assert image.shape[0] > 500 and image[..., :3].std() > 0.05  # a drawing, not a blank page
    assert main(["preview", "panda-pair", "--scenario", "nope", "--out", str(tmp_path)]) == 2
