"""The scenarios of model §4, stated by :func:`problems.statement.statement` like any user's."""

from __future__ import annotations

import math

import numpy as np

from problems.statement import Scenario, statement
from problems.target import Box, Target
from trajopt.pose import Pose

ARM0 = (0.0, 45.0, 0.0, -90.0, 0.0, 45.0, 0.0)  # deg
STAR_A = (20.0, 60.0, -30.0, -100.0, 15.0, 40.0, 10.0)
STAR_B = (-35.0, 50.0, 20.0, -80.0, -10.0, 30.0, 0.0)
GRASP_ROT = ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0))  # z along the target's +x


def rad(*deg: float) -> np.ndarray:
    return np.deg2rad(np.array(deg, dtype=float))


# model §4: a 0.6 m cube spinning about its x axis, a principal axis of a cube (any inertia of
# equal moments); model §4 states no clearance to it, so the cube is drawn, not checked
SPINNING = Target(position=(3.3, 0.0, 0.0), rate=(math.radians(2.0), 0.0, 0.0),
                  inertia=(6.0, 6.0, 6.0),
                  grasps=(Pose((-0.3, 0.3, 0.0), GRASP_ROT), Pose((-0.3, -0.3, 0.0), GRASP_ROT)),
                  boxes=(Box((0.3, 0.3, 0.3), name="cube", checked=False),))

# a rocket-body-like target (a 0.8 × 0.8 × 1.8 m box of 500 kg, axisymmetric about its z axis)
# with a panel at its +z end, in a flat spin about its x axis (2°/s) that nutates: 0.5°/s
# about z makes the spin axis precess; drifting toward the robot at 2 mm/s and sideways at
# 1 mm/s. Grasps on its −x face, at x = 3.2 m at t = 0: 0.3 m beyond the end effectors at θ₀.
ROCKET_BODY = Target(position=(3.6, 0.0, 0.0), velocity=(-0.002, 0.001, 0.0),
                     inertia=(161.7, 161.7, 53.3), rate=tuple(rad(2.0, 0.0, 0.5)),
                     grasps=(Pose((-0.4, 0.3, 0.0), GRASP_ROT),
                             Pose((-0.4, -0.3, 0.0), GRASP_ROT)),
                     boxes=(Box((0.4, 0.4, 0.9), name="body"),
                            Box((0.02, 0.4, 0.4), center=(0.0, 0.0, 1.3), name="panel")),
                     corridor=0.15, corridor_links=2)

SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    statement("dual_arm_reach", "dasr7", rad(*ARM0, *ARM0),
              rad(*STAR_A, *STAR_B), "phi_int",
              "DASR-7, both arms to the poses of θ*ᵃ, θ*ᵇ; min Φ_int"),
    statement("dual_arm_reactionless", "dasr7", rad(*ARM0, *ARM0),
              rad(*STAR_A, *STAR_B), "tf",
              "DASR-7, both arms to the poses of θ*ᵃ, θ*ᵇ with Φ_f ≤ 0.1°; min t_f",
              reactionless=True),
    statement("dual_arm_capture", "dasr7", rad(*ARM0, *ARM0), SPINNING, "phi_int",
              "DASR-7, both arms meet the grasp frames of a target spinning at 2°/s at "
              "t_f ∈ [20, 120] s, with its velocity; min Φ_int",
              defaults={"tf_bounds": (20.0, 120.0)}),
    statement("dual_arm_capture_tumbling", "dasr7", rad(*ARM0, *ARM0), ROCKET_BODY, "phi_int",
              "DASR-7, both arms meet the grasp frames of a nutating, drifting rocket body at "
              "t_f ∈ [20, 120] s, with their velocity, clear of its body and panel; min Φ_int",
              defaults={"tf_bounds": (20.0, 120.0)}),
    statement("single_arm_reach", "single_arm", rad(*ARM0), rad(*STAR_A),
              "phi_int", "single-arm robot, arm a to the pose of θ*ᵃ; min Φ_int"),
    # model §4 names θ* = (100°, −40°); with the base floating, that point lies beyond what a
    # degree-6 curve reaches within ±170° (best e_p 0.173 m, by the PSO and IPOPT alike), so
    # the nearest reachable target is used: joint 2 at −60°.
    statement("planar_reach", "planar2", rad(30.0, 60.0), rad(100.0, -60.0),
              "phi_int", "planar two-link robot, end-effector position to that of θ* = (100°, "
              "−60°); min Φ_int", orientation=False, capsule_links=(),
              defaults={"degree": 6}),
)}
