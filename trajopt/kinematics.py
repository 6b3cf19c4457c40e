"""Free-floating kinematics of a revolute tree on a floating base, derived once in CasADi SX.

Everything here is expressed in the base frame Σ_b (origin at the base's reference point, which
for the bundled robots is the base CoM) and depends on the joint angles θ (rad) only, not on the
base pose.  With zero linear and angular momentum (model §1):

* system CoM ``c(θ)``; locked inertia ``Ĩ(θ)`` about the system CoM; coupling ``H̃(θ)`` with
  ``L_b = Ĩ ω_b + H̃ θ̇``;
* base angular velocity ``ω_b = −Ĩ⁻¹ H̃ θ̇`` and base linear velocity ``v_b = −ω_b × c − J_c θ̇``
  (the base origin's velocity, in Σ_b), which together are Pinocchio's free-flyer velocity;
* the generalized Jacobian J_g (seed Eq. 5) of every end effector.

Ĩ and H̃ θ̇ come from composite bodies (:func:`composite_momentum`): one backward pass over the
tree in the joints' own frames, where each joint's rotation is about a fixed axis, instead of
every link's inertia rotated into Σ_b (about half the operations of ω_b, the rollout's kernel).

In the fixed-base mode the base is held at the origin: ω_b ≡ 0 and v_b ≡ 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from trajopt.robot import Robot
from trajopt.spatial import axis_rotation, inverse_sym3, skew

ONE_DIRECTION = {"max_num_dir": 1}
"""Options of the kernels that graphs call directly (not through a map): their derivatives take
one direction per call, so that a sweep of a graph in several directions
(:data:`problems.derivatives.DIRECTIONS`) calls a kernel's one-direction derivative for each,
where CasADi would generate the kernel's code anew for all of them at once (a kernel mapped over
samples is derived in its map's directions whatever its options)."""

BASES = ("floating", "fixed")
AXIS_OF = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
           "JointModelRZ": (0.0, 0.0, 1.0)}


@dataclass
class Body:
    """Symbolic state of one body (the base or a link) in Σ_b."""

    rot: ca.SX  # 3×3, body (joint) frame → Σ_b
    pos: ca.SX  # joint-frame origin, m
    com: ca.SX  # CoM, m
    omega: ca.SX  # angular velocity relative to the base, per unit joint rate
    vel_com: ca.SX  # CoM velocity relative to the base
    mass: float


def constant(values: np.ndarray) -> ca.DM:
    """A numeric model constant as a sparse DM: entries within 1e-12 of 0 or ±1 are snapped.

    URDF angles such as π/2 leave cos(π/2) ≈ 6e-17 in Pinocchio's placements; snapping them makes
    the zeros structural, so CasADi drops the products they would cost in every kernel.
    """
    arr = np.array(values, dtype=float)
    for target in (0.0, 1.0, -1.0):
        arr[np.abs(arr - target) < 1e-12] = target
    return ca.sparsify(ca.DM(arr))


def point_inertia(d: np.ndarray | ca.SX) -> ca.SX | ca.DM:
    """S(d) = |d|² E − d dᵀ: the inertia of a unit mass at d about the origin."""
    return ca.dot(d, d) * ca.DM.eye(3) - d @ d.T


def rotated_symmetric(rot: ca.SX, sym: ca.SX) -> ca.SX:
    """R S Rᵀ of a symmetric S, each of its six distinct entries computed once."""
    m = rot @ sym
    upper = {(i, j): ca.dot(m[i, :].T, rot[j, :].T) for i in range(3) for j in range(i, 3)}
    return ca.vertcat(*[ca.horzcat(*[upper[min(i, j), max(i, j)] for j in range(3)])
                        for i in range(3)])


@dataclass
class Subtree:
    """A body and everything outboard of it, in its joint frame about the frame's origin."""

    mass: float
    first: ca.SX  # first moment Σ m_b (com_b − origin), kg m
    inertia: ca.SX  # 3×3 inertia about the origin, kg m²
    ang: ca.SX  # angular momentum about the origin from the subtree's own joint rates
    lin: ca.SX  # linear momentum from the same rates

    def add_child(self, child: Subtree, rot: ca.SX, t: np.ndarray) -> None:
        """Add ``child``, whose frame is at ``t`` (m) with rotation ``rot`` in this frame
        (parallel-axis theorem: Σ m S(y + t) = Σ m S(y) + m S(t) + 2(M·t)E − M tᵀ − t Mᵀ)."""
        first = rot @ child.first
        lin = rot @ child.lin
        tc = constant(t)
        self.inertia = (self.inertia + rotated_symmetric(rot, child.inertia)
                        + constant(child.mass * np.array(point_inertia(ca.DM(t))))
                        + 2 * ca.dot(first, tc) * ca.DM.eye(3) - first @ tc.T - tc @ first.T)
        self.first = self.first + first + constant(child.mass * np.asarray(t))
        self.mass += child.mass
        self.ang = self.ang + rot @ child.ang + ca.cross(tc, lin)
        self.lin = self.lin + lin


def composite_momentum(model: pin.Model, local: dict[int, ca.SX],
                       rate: ca.SX) -> tuple[ca.SX, ...]:
    """System CoM c (m), locked inertia Ĩ about c (kg m²) and angular momentum H̃ θ̇ about c
    (kg m² per unit time of ``rate``) with the base held still, all in Σ_b, by composite bodies.

    ``local[i]`` is joint i's frame in its parent's (constant placement · rotation about the
    joint's fixed axis). Backward over the joints, each subtree is kept in its joint frame about
    the joint: adding a child costs one rotation by its ``local`` and a constant shift. Joint j
    moves its subtree as a rigid body about its axis a_j, which adds J_j a_j θ̇_j (J_j: the
    subtree's inertia about the joint) to the angular and a_j × M_j θ̇_j (M_j: its first
    moment) to the linear momentum; moved to the base these give the momentum h_O about the
    base origin, and about c: h_O − c × p.
    """
    children: dict[int, list[int]] = {i: [] for i in range(1, model.njoints)}
    for i in range(2, model.njoints):
        children[model.parents[i]].append(i)
    subtrees: dict[int, Subtree] = {}
    for i in range(model.njoints - 1, 0, -1):
        body = model.inertias[i]
        lever = np.array(body.lever)
        own = np.array(body.inertia) + body.mass * np.array(point_inertia(ca.DM(lever)))
        sub = Subtree(float(body.mass), ca.SX(constant(body.mass * lever)),
                      ca.SX(constant(own)), ca.SX.zeros(3), ca.SX.zeros(3))
        for k in children[i]:
            placement = model.jointPlacements[k]
            sub.add_child(subtrees.pop(k), local[k], np.array(placement.translation))
        if i > 1:
            axis = constant(joint_axis(model, i))
            sub.ang = sub.ang + rate[i - 2] * (sub.inertia @ axis)
            sub.lin = sub.lin + rate[i - 2] * ca.cross(axis, sub.first)
        subtrees[i] = sub
    whole = subtrees[1]
    c = whole.first * (1 / whole.mass)
    locked = whole.inertia - whole.mass * point_inertia(c)
    return c, locked, whole.ang - ca.cross(c, whole.lin)


def joint_axis(model: pin.Model, i: int) -> np.ndarray:
    """Unit axis of revolute joint ``i`` of a Pinocchio model, in the joint frame."""
    kind = model.joints[i].shortname()
    if kind in AXIS_OF:
        return np.array(AXIS_OF[kind])
    return np.asarray(model.joints[i].extract().axis, dtype=float).ravel()


class FreeFloatingModel:
    """CasADi expressions and Functions of the free-floating (or fixed-base) kinematics.

    Args:
        robot: the robot whose Pinocchio model supplies joint placements, axes and inertias.
        base: ``"floating"`` (default) or ``"fixed"``.
    """

    def __init__(self, robot: Robot, base: str = "floating") -> None:
        if base not in BASES:
            raise ValueError(f"unknown base mode {base!r}; valid: {list(BASES)}")
        self.robot = robot
        self.base = base
        self.n = robot.n_joints
        self.mass = robot.total_mass
        theta = ca.SX.sym("theta", self.n)
        rate = ca.SX.sym("theta_dot", self.n)
        e = self.expressions(theta, rate)
        self.joint_poses = ca.Function("joint_poses", [theta], [ca.horzcat(*e["rots"]),
                                                                 ca.horzcat(*e["pos"])],
                                       ["theta"], ["rot", "pos"])
        self.link_coms = ca.Function("link_coms", [theta], [ca.horzcat(*e["coms"])],
                                     ["theta"], ["com"])
        self.system_com = ca.Function("system_com", [theta], [e["c"]], ["theta"], ["c"],
                                      ONE_DIRECTION)
        self.locked_inertia = ca.Function("locked_inertia", [theta], [e["I"]],
                                          ["theta"], ["I"])
        self.coupling = ca.Function("coupling", [theta], [e["H"]], ["theta"], ["H"])
        self.base_omega = ca.Function("base_omega", [theta, rate], [ca.cse(e["omega_b"])],
                                      ["theta", "theta_dot"], ["omega_b"])
        self.base_twist = ca.Function("base_twist", [theta, rate],
                                      [ca.vertcat(e["v_b"], e["omega_b"])],
                                      ["theta", "theta_dot"], ["twist"])
        self.ee_poses = ca.Function("ee_poses", [theta], [ca.horzcat(*e["ee_pos"]),
                                                           ca.horzcat(*e["ee_rot"])],
                                    ["theta"], ["pos", "rot"])
        zeros = ca.DM.zeros(3, 3)
        m_eye = self.mass * ca.DM.eye(3)
        centroidal = ca.vertcat(
            ca.horzcat(m_eye, -self.mass * skew(e["c"]), self.mass * e["J_c"]),
            ca.horzcat(zeros, e["I"], e["H"]),
        )
        self.centroidal_map = ca.Function("centroidal_map", [theta], [centroidal],
                                          ["theta"], ["A"])
        self.generalized_jacobian = ca.Function("generalized_jacobian", [theta],
                                                [ca.vertcat(*e["J_g"])], ["theta"], ["J_g"],
                                                ONE_DIRECTION)
        self.n_arms = len(robot.arms)

    def expressions(self, theta: ca.SX, rate: ca.SX) -> dict:
        """All kinematic expressions for symbols θ (rad) and θ̇ (rad per unit time).

        Velocities are linear in ``rate``, so passing dθ/dτ gives rates per unit normalised time.
        """
        model = self.robot.model
        base_inertia = model.inertias[1]
        bodies = {1: Body(ca.SX.eye(3), ca.SX.zeros(3), ca.SX(base_inertia.lever),
                          ca.SX.zeros(3), ca.SX.zeros(3), float(base_inertia.mass))}
        local = {}  # joint frame in its parent's frame
        for i in range(2, model.njoints):
            parent = bodies[model.parents[i]]
            placement = model.jointPlacements[i]
            j = i - 2
            axis_b = parent.rot @ constant(placement.rotation @ joint_axis(model, i))
            local[i] = constant(placement.rotation) @ axis_rotation(joint_axis(model, i),
                                                                    theta[j])
            rot = parent.rot @ local[i]
            pos = parent.pos + parent.rot @ constant(placement.translation)
            omega = parent.omega + axis_b * rate[j]
            vel_origin = parent.vel_com + ca.cross(parent.omega, pos - parent.com)
            inertia = model.inertias[i]
            com = pos + rot @ constant(inertia.lever)
            vel_com = vel_origin + ca.cross(omega, com - pos)
            bodies[i] = Body(rot, pos, com, omega, vel_com, float(inertia.mass))
        links = [bodies[i] for i in range(1, model.njoints)]
        c, locked, h = composite_momentum(model, local, rate)
        coupling = ca.jacobian(h, rate)
        vel_c = sum((b.mass * b.vel_com for b in links), ca.SX.zeros(3)) / self.mass
        j_c = ca.jacobian(vel_c, rate)
        if self.base == "fixed":
            omega_b = ca.SX.zeros(3)
            v_b = ca.SX.zeros(3)
            j_omega = ca.SX.zeros(3, self.n)
        else:
            inv = inverse_sym3(locked)
            omega_b = -inv @ h
            v_b = -ca.cross(omega_b, c) - vel_c
            j_omega = -inv @ coupling
        ee_pos, ee_rot, j_g = [], [], []
        for arm in self.robot.arms:
            frame = model.frames[arm.ee_frame]
            body = bodies[frame.parentJoint]
            pe = body.pos + body.rot @ constant(frame.placement.translation)
            ee_pos.append(pe)
            ee_rot.append(body.rot @ constant(frame.placement.rotation))
            j_v = ca.jacobian(body.vel_com + ca.cross(body.omega, pe - body.com), rate)
            j_w = ca.jacobian(body.omega, rate)
            if self.base == "fixed":
                j_g.append(ca.vertcat(j_v, j_w))
            else:
                j_g.append(ca.vertcat(-skew(pe - c) @ j_omega + j_v - j_c, j_omega + j_w))
        return {
            "rots": [b.rot for b in links[1:]], "pos": [b.pos for b in links[1:]],
            "coms": [b.com for b in links], "c": c, "I": locked, "H": coupling,
            "J_c": j_c, "omega_b": omega_b, "v_b": v_b, "ee_pos": ee_pos, "ee_rot": ee_rot,
            "J_g": j_g,
        }
