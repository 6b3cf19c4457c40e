"""Independent numerical routes through Pinocchio: the reference the CasADi model is tested against.

Nothing here uses the CasADi model. Base twists come from Pinocchio's centroidal momentum matrix,
torques from its RNEA/CRBA with a free-flyer root (:mod:`trajopt.dynamics`, also what the planner
reports), motion from its ABA integrated by scipy. Frames
as in the rest of trajopt: quaternions scalar first (w, x, y, z), twists ``[v_b, ω_b]`` in Σ_b.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from trajopt import libm
from trajopt.bezier import derivative_basis
from trajopt.dynamics import joint_torques, zero_momentum_twist
from trajopt.quadrature import gauss_legendre, lagrange
from trajopt.robot import Robot
from trajopt.rollout import NODES  # the scheme's constant, not the CasADi model

JointMotion = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product of scalar-first quaternions."""
    return np.concatenate([[p[0] * q[0] - p[1:] @ q[1:]],
                           p[0] * q[1:] + q[0] * p[1:] + np.cross(p[1:], q[1:])])


def quat_to_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a scalar-first unit quaternion, through Pinocchio."""
    w, x, y, z = q / np.linalg.norm(q)
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def system_com(robot: Robot, theta: np.ndarray) -> np.ndarray:
    """System CoM c(θ) (m) in Σ_b, by Pinocchio; with the base at the origin at t = 0 it is the
    fixed r_g in Σ_I."""
    return pin.centerOfMass(robot.model, robot.data, robot.configuration(theta))


def base_pose_from_com(robot: Robot, theta: np.ndarray, quat: np.ndarray,
                       r_g: np.ndarray) -> np.ndarray:
    """Base position r_b = r_g − R_b c(θ) (Σ_I) with the system CoM fixed at r_g."""
    return r_g - quat_to_rotation(quat) @ system_com(robot, theta)


def ee_poses(robot: Robot, theta: np.ndarray, quat: np.ndarray,
             base_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """End-effector positions (n_arms, 3) and rotations (n_arms, 3, 3) in Σ_I by Pinocchio FK."""
    model, data = robot.model, robot.data
    pin.framesForwardKinematics(model, data, robot.configuration(theta, quat, base_pos))
    frames = [data.oMf[arm.ee_frame] for arm in robot.arms]
    return (np.array([f.translation for f in frames]), np.array([f.rotation for f in frames]))


def arm_points(robot: Robot, theta: np.ndarray, quat: np.ndarray,
               base_pos: np.ndarray) -> np.ndarray:
    """Joint origins, then the end effector, of every arm in Σ_I (m): (n_arms, n_arm + 1, 3).

    Consecutive points bound the links (the capsule axes), by Pinocchio FK.
    """
    model, data = robot.model, robot.data
    pin.framesForwardKinematics(model, data, robot.configuration(theta, quat, base_pos))
    return np.array([[data.oMi[j + 2].translation for j in arm.joints]
                     + [data.oMf[arm.ee_frame].translation] for arm in robot.arms])


def attitude_loop(robot: Robot, control_points: np.ndarray, steps: int,
                  nodes: int = NODES) -> np.ndarray:
    """Base quaternions (N+1, 4) at the step ends τ_k = k/N of the rollout, by a Python loop.

    Same scheme as :mod:`trajopt.rollout` (ω_b at ``nodes`` Gauss–Legendre nodes per step, a
    6th-order Magnus step per gap between them from their interpolating polynomial at the gap's
    three Gauss points, applied by the quaternion exponential), but every twist comes from
    Pinocchio's centroidal map.
    """
    p = np.asarray(control_points, dtype=float)
    degree = p.shape[1] - 1
    h = 1.0 / steps
    node, _ = gauss_legendre(nodes)
    tau = ((np.arange(steps)[:, None] + node) * h).ravel()
    theta = (p @ derivative_basis(degree, tau, 0)).T
    dtheta = (p @ derivative_basis(degree, tau, 1)).T
    omega = np.array([zero_momentum_twist(robot, th, d)[3:]
                      for th, d in zip(theta, dtheta, strict=True)]).reshape(steps, nodes, 3)
    offset = np.sqrt(15.0) / 10.0
    edges = np.concatenate([[0.0], node, [1.0]])
    quats = [np.array([1.0, 0.0, 0.0, 0.0])]
    for w in omega:
        q = quats[-1]
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            length = (b - a) * h
            w1, w2, w3 = (sum(weight * w_j for weight, w_j in zip(
                lagrange(node, a + (b - a) * c), w, strict=True))
                for c in (0.5 - offset, 0.5, 0.5 + offset))  # sums, not a BLAS product
            # Blanes et al. (2009), for Y' = A Y with A = -[w]x, whose bracket is b x a
            a1 = length * w2
            a2 = np.sqrt(15.0) * length / 3 * (w3 - w1)
            a3 = 10 * length / 3 * (w3 - 2 * w2 + w1)
            c1 = np.cross(a2, a1)
            c2 = -np.cross(2 * a3 + c1, a1) / 60
            phi = a1 + a3 / 12 + np.cross(a2 + c2, -20 * a1 - a3 + c1) / 240
            half = np.linalg.norm(phi) / 2
            q = quat_multiply(q, np.concatenate([[float(libm.cos(half))],
                                                 libm.sinc(half / np.pi) / 2 * phi]))
        quats.append(q)
    return np.array(quats)


def rollout_loop(robot: Robot, control_points: np.ndarray, steps: int) -> dict[str, np.ndarray]:
    """The rollout of :mod:`trajopt.rollout` as a Python loop over Pinocchio calls.

    :func:`attitude_loop`, then base positions from the fixed CoM and end-effector poses from
    Pinocchio's forward kinematics: the independent reference of the tests and the baseline of
    the benchmarks. Returns ``quat`` (N+1, 4), ``base_pos`` (N+1, 3), ``ee_pos``
    (N+1, n_arms, 3) and ``ee_rot`` at the step ends.
    """
    p = np.asarray(control_points, dtype=float)
    quats = attitude_loop(robot, p, steps)
    theta = (p @ derivative_basis(p.shape[1] - 1, np.linspace(0.0, 1.0, steps + 1), 0)).T
    r_g = system_com(robot, theta[0])
    base, ee_pos, ee_rot = [], [], []
    for th, q in zip(theta, quats, strict=True):
        base.append(base_pose_from_com(robot, th, q, r_g))
        pos, rot = ee_poses(robot, th, q, base[-1])
        ee_pos.append(pos)
        ee_rot.append(rot)
    return {"quat": quats, "base_pos": np.array(base), "ee_pos": np.array(ee_pos),
            "ee_rot": np.array(ee_rot)}


def replay_kinematics(robot: Robot, motion: JointMotion, tf: float,
                      rtol: float = 1e-11, atol: float = 1e-13) -> np.ndarray:
    """Final base quaternion after following θ(t) with zero momentum, by solve_ivp (DOP853).

    ``motion(t)`` returns (θ, θ̇, θ̈) at time t ∈ [0, tf].
    """
    def rhs(t: float, q: np.ndarray) -> np.ndarray:
        th, thd, _ = motion(t)
        w = zero_momentum_twist(robot, th, thd)[3:]
        return 0.5 * quat_multiply(q, np.concatenate([[0.0], w]))

    sol = solve_ivp(rhs, (0.0, tf), [1.0, 0.0, 0.0, 0.0], method="DOP853", rtol=rtol,
                    atol=atol)
    q = sol.y[:, -1]
    return q / np.linalg.norm(q)


def replay_dynamics(robot: Robot, motion: JointMotion, tf: float, theta0: np.ndarray,
                    rtol: float = 1e-11, atol: float = 1e-12) -> dict[str, np.ndarray]:
    """Drive Pinocchio's forward dynamics (ABA, free flyer, zero gravity) with the torques of
    :func:`joint_torques` along ``motion`` and integrate from rest by solve_ivp (DOP853).

    The torques are open loop: they depend on t only, never on the simulated state. Returns the
    final ``theta``, ``base_quat``, ``base_pos`` (Σ_I), ``ee_pos`` (n_arms, 3) and ``ee_rot``.
    """
    model, data = robot.model, robot.data
    n = robot.n_joints

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        pos, quat, th, v = y[:3], y[3:7], y[7:7 + n], y[7 + n:]
        plan = motion(t)
        tau = joint_torques(robot, *(np.atleast_2d(a) for a in plan))[0]
        q = robot.configuration(th, quat / np.linalg.norm(quat), pos)
        acc = pin.aba(model, data, q, v, np.concatenate([np.zeros(6), tau]))
        return np.concatenate([quat_to_rotation(quat) @ v[:3],
                               0.5 * quat_multiply(quat, np.concatenate([[0.0], v[3:6]])),
                               v[6:], acc])

    y0 = np.concatenate([np.zeros(3), [1.0, 0.0, 0.0, 0.0], theta0, np.zeros(6 + n)])
    sol = solve_ivp(rhs, (0.0, tf), y0, method="DOP853", rtol=rtol, atol=atol)
    y = sol.y[:, -1]
    quat = y[3:7] / np.linalg.norm(y[3:7])
    ee_pos, ee_rot = ee_poses(robot, y[7:7 + n], quat, y[:3])
    return {"theta": y[7:7 + n], "base_quat": quat, "base_pos": y[:3], "ee_pos": ee_pos,
            "ee_rot": ee_rot}


def capsule_geometry(robot: Robot, links: tuple[int, ...], radius: float,
                     box_half: tuple[float, float, float] | None) -> pin.GeometryModel:
    """Pinocchio/coal collision geometry: a capsule around each checked link, the base box
    (none when ``box_half`` is None).

    Link k of an arm spans its joint and the next joint (or the end effector). The collision
    pairs are in the order of :func:`trajopt.distance.capsule_pairs`.
    """
    import coal

    from trajopt.distance import capsule_pairs

    model = robot.model
    geom = pin.GeometryModel()
    ids: dict = {}
    for a, arm in enumerate(robot.arms):
        tips = [model.jointPlacements[j + 2].translation for j in arm.joints[1:]]
        tips.append(model.frames[arm.ee_frame].placement.translation)
        for k in links:
            tip = np.asarray(tips[k - 1], dtype=float)
            length = float(np.linalg.norm(tip))
            axis = np.cross([0.0, 0.0, 1.0], tip / length)
            angle = float(libm.arctan2(np.linalg.norm(axis), tip[2] / length))
            rot = pin.exp3(axis / max(np.linalg.norm(axis), 1e-300) * angle) \
                if np.linalg.norm(axis) > 1e-12 else np.eye(3)
            placement = pin.SE3(rot, tip / 2)
            ids[(a, k)] = geom.addGeometryObject(pin.GeometryObject(
                f"{arm.name}{k}", arm.joints[k - 1] + 2, placement,
                coal.Capsule(radius, length)))
    if box_half is not None:
        ids[None] = geom.addGeometryObject(pin.GeometryObject(
            "base", 1, pin.SE3.Identity(), coal.Box(*(2 * np.asarray(box_half)))))
    for first, second in capsule_pairs(len(robot.arms), links, base=box_half is not None):
        geom.addCollisionPair(pin.CollisionPair(ids[first], ids[second]))
    return geom


def capsule_clearances(robot: Robot, geom: pin.GeometryModel, theta: np.ndarray) -> np.ndarray:
    """Clearance (m) of every collision pair of ``geom`` at joint angles θ, by coal."""
    data = geom.createData()
    pin.computeDistances(robot.model, robot.data, geom, data, robot.configuration(theta))
    return np.array([r.min_distance for r in data.distanceResults])
