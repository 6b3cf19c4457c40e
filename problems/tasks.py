"""Tasks: the end-effector frames each arm must reach at t_f, in Σ_I (SPEC §4).

``frames(tf)`` works on numbers and on CasADi symbols, so a task tied to clock time (the tumbling
target) differentiates through t_f like every other term.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from trajopt.kinematics import FreeFloatingModel


@dataclass(frozen=True)
class Frame:
    """A goal frame: position (m), rotation (3×3) and, for moving goals, linear velocity (m/s)."""

    pos: ca.DM | ca.MX
    rot: ca.DM | ca.MX
    vel: ca.DM | ca.MX | None = None


@dataclass(frozen=True)
class StaticTargets:
    """Targets at the end-effector poses that fixed-base FK gives at θ* (base at the origin).

    Attributes:
        theta_star: θ* for the whole joint vector, rad.
    """

    theta_star: np.ndarray

    moving = False

    def frames(self, model: FreeFloatingModel, tf) -> list[Frame]:
        """One goal frame per arm (independent of ``tf``)."""
        pos, rot = (np.array(a) for a in model.ee_poses(self.theta_star))
        return [Frame(ca.DM(pos[:, a]), ca.DM(rot[:, 3 * a:3 * a + 3]))
                for a in range(model.n_arms)]


@dataclass(frozen=True)
class Pose:
    """A goal pose of one end effector in Σ_I.

    Attributes:
        position: m, shape (3,).
        rotation: end-effector frame → Σ_I, a 3×3 rotation matrix.
    """

    position: np.ndarray
    rotation: np.ndarray

    def checked(self, field: str) -> Pose:
        """A float copy, or ValueError naming ``field``: finite, shapes (3,) and (3, 3), and a
        rotation (orthonormal to 1e-6, determinant +1)."""
        try:
            pos = np.array(self.position, dtype=float)
            rot = np.array(self.rotation, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{field} must hold numbers, got {self!r}") from None
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"{field}.position must be 3 finite numbers (m), got "
                             f"{self.position!r}")
        if rot.shape != (3, 3) or not np.all(np.isfinite(rot)):
            raise ValueError(f"{field}.rotation must be a finite 3x3 matrix, got "
                             f"{self.rotation!r}")
        if np.abs(rot.T @ rot - np.eye(3)).max() > 1e-6 or np.linalg.det(rot) < 0:
            raise ValueError(f"{field}.rotation is not a rotation (RᵀR = I, det R = +1 to "
                             f"1e-6), got {rot.tolist()!r}")
        return Pose(pos, rot)


@dataclass(frozen=True)
class PoseTargets:
    """Targets given as one :class:`Pose` per arm, in Σ_I."""

    poses: tuple[Pose, ...]

    moving = False

    def frames(self, model: FreeFloatingModel, tf) -> list[Frame]:
        """One goal frame per arm (independent of ``tf``)."""
        return [Frame(ca.DM(p.position), ca.DM(p.rotation)) for p in self.poses]


def rot_x(angle) -> ca.MX | ca.DM:
    """Rotation about x by ``angle`` (rad); numbers or CasADi symbols."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


@dataclass(frozen=True)
class TumblingTarget:
    """A cube spinning about its own x axis, with one grasp frame per arm on its −x face.

    Attributes:
        center: CoM of the target in Σ_I, m (fixed: the target does not translate).
        spin_rate: angular rate about the target's x axis, rad/s.
        grasps: grasp-frame origins in the target frame, one per arm, m.
        grasp_rot: grasp-frame orientation in the target frame (its z axis into the target).
        half_size: half the cube's edge, m (for drawing).
    """

    center: tuple[float, float, float]
    spin_rate: float
    grasps: tuple[tuple[float, float, float], ...]
    grasp_rot: tuple[tuple[float, ...], ...]
    half_size: float

    moving = True

    def rotation(self, t) -> ca.MX | ca.DM:
        """Target orientation at time t (s), target → Σ_I; the axes start along Σ_I."""
        return rot_x(self.spin_rate * t)

    def frames(self, model: FreeFloatingModel, tf) -> list[Frame]:
        """Each arm's grasp frame at time ``tf``: pose and the grasp point's linear velocity."""
        if len(self.grasps) != model.n_arms:
            raise ValueError(f"the target has {len(self.grasps)} grasp frames for "
                             f"{model.n_arms} arms")
        rot = self.rotation(tf)
        spin = ca.DM([self.spin_rate, 0.0, 0.0])
        out = []
        for g in self.grasps:
            arm = rot @ ca.DM(g)
            out.append(Frame(ca.DM(self.center) + arm, rot @ ca.DM(self.grasp_rot),
                             ca.cross(spin, arm)))
        return out
