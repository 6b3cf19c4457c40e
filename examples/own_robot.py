"""Your own robot, from URDF files to a plan: two Franka Panda arms (example-robot-data) mounted
on a 150 kg spacecraft of your own, both hands to new poses with the least attitude disturbance.
The tutorial of docs/own-robot.md, step by step. Needs ``pip install -e ".[robots]"``.

    python examples/own_robot.py
"""

import math
from pathlib import Path

import numpy as np

import trajopt
from problems.robots import example_robot_data
from trajopt.survey import survey

panda = example_robot_data("panda_description/urdf/panda.urdf")

# 1. What the arm's URDF holds: joints, limits, links, and what to lock for an end effector.
print(survey(panda, ["panda_hand_tcp"]))          # the fingers are prismatic: locked below

# 2. Two arms on a spacecraft: one URDF whose root link is the base (Σ_b at its CoM).
forward = (0.0, math.pi / 2, 0.0)                 # rpy: each arm's z axis along base +x
urdf = trajopt.mount_arms(
    trajopt.Base(mass=150.0, inertia=(16.0, 16.0, 16.0)),           # kg, kg·m² about the CoM
    [trajopt.Mount(panda, "a_", (0.4, 0.3, 0.0), forward),           # m, in Σ_b
     trajopt.Mount(panda, "b_", (0.4, -0.3, 0.0), forward)],
    Path("panda_pair.urdf"))

# 3. The robot: plan the 14 arm joints, lock everything else (the four fingers).
arm_joints = [f"{arm}_panda_joint{i}" for arm in "ab" for i in range(1, 8)]
robot = trajopt.Robot(urdf, ["a_panda_hand_tcp", "b_panda_hand_tcp"],
                      acc_limit=math.radians(1.0), vel_limit=math.radians(6.0),
                      arm_names=["a", "b"], joints=arm_joints, strict=True)
print(robot, robot.joint_names)                   # the order of θ

# 4. The task: from the "ready" posture, each hand to the pose of another posture.
ready = np.array([0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4])
theta0 = np.concatenate([ready, ready])
goals = robot.ee_poses(theta0 + np.radians([17, -17, 11, 15, 6, 13, 9, -17, -17, -11, 15, -6,
                                            13, -11]))              # fixed-base FK → Poses
problem = trajopt.define(robot, theta0, goals, objective="phi_int",
                         capsule_radius=0.06, base_box=(0.4, 0.4, 0.4))

# 5. A plan: IPOPT from the default guess, checked against the success criterion.
result = trajopt.Ipopt().solve(problem)
m = problem.metrics(result.x)
print(f"{result.message}; success {m['success']}: e_p {m['e_p'] * 1e3:.2f} mm, "
      f"Φ_f {math.degrees(m['phi_f']):.4f}°, d_min {m['d_min']:.3f} m, t_f {m['tf']:.0f} s")
