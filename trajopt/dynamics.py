"""Free-floating inverse dynamics by Pinocchio: the joint torques a planned motion needs.

With no external force on the base (seed Eq. 2, f_b = f_e = 0) and zero momentum, the base twist
follows from the joint rates and the base acceleration from the first six rows of M a + b = 0.
Zero gravity. The tests check these against Pinocchio's other routes (ABA replays).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from trajopt.robot import Robot


def zero_momentum_twist(robot: Robot, theta: np.ndarray, theta_dot: np.ndarray) -> np.ndarray:
    """Base twist [v_b, ω_b] (Σ_b) that makes the centroidal momentum zero, by Pinocchio's A_g."""
    model, data = robot.model, robot.data
    a_g = pin.computeCentroidalMap(model, data, robot.configuration(theta))
    return -np.linalg.solve(a_g[:, :6], a_g[:, 6:] @ theta_dot)


def joint_torques(robot: Robot, theta: np.ndarray, theta_dot: np.ndarray,
                  theta_ddot: np.ndarray, base: str = "floating") -> np.ndarray:
    """Joint torques (N·m) along samples (K, n) of a motion, by inverse dynamics (seed Eq. 2).

    Free floating: f_b = 0, so the base acceleration solves the first six rows of M a + b = 0;
    the twist is the zero-momentum one. Fixed base: the base is held still. Zero gravity.
    """
    model, data = robot.model, robot.data
    out = np.empty_like(np.asarray(theta_ddot, dtype=float))
    for k, (th, thd, thdd) in enumerate(zip(theta, theta_dot, theta_ddot, strict=True)):
        q = robot.configuration(th)
        twist = np.zeros(6) if base == "fixed" else zero_momentum_twist(robot, th, thd)
        v = np.concatenate([twist, thd])
        bias = pin.rnea(model, data, q, v, np.zeros(model.nv))
        mass = pin.crba(model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        a_base = np.zeros(6) if base == "fixed" else \
            -np.linalg.solve(mass[:6, :6], mass[:6, 6:] @ thdd + bias[:6])
        out[k] = mass[6:, :6] @ a_base + mass[6:, 6:] @ thdd + bias[6:]
    return out
