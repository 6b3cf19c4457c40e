"""Tasks: the end-effector frames each arm must reach at t_f, in Σ_I (model §4).

A task is a kind of goal (poses here, or a tumbling :class:`~problems.target.Target`) and its
numbers (:meth:`numbers`: named
float vectors). The compiled code takes the numbers as inputs and builds the frames from them
with the class's ``frames_of``, which works on numbers and on CasADi symbols
alike: a new goal of the same kind reuses the code, and a task tied to clock time (the tumbling
target) differentiates through t_f like every other term.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from trajopt.kinematics import FreeFloatingModel
from trajopt.pose import Pose


@dataclass(frozen=True)
class Frame:
    """A goal frame: position (m), rotation (3×3) and, for moving goals, linear velocity (m/s)."""

    pos: ca.DM | ca.MX
    rot: ca.DM | ca.MX
    vel: ca.DM | ca.MX | None = None


def pose_numbers(positions: list[np.ndarray], rotations: list[np.ndarray]
                 ) -> dict[str, np.ndarray]:
    """``goal_pos`` (3 per arm, m, Σ_I) and ``goal_rot`` (9 per arm: each rotation matrix
    column-major, end effector → Σ_I) of one goal pose per arm."""
    return {"goal_pos": np.concatenate([np.asarray(p, dtype=float).ravel() for p in positions]),
            "goal_rot": np.concatenate([np.asarray(r, dtype=float).ravel(order="F")
                                        for r in rotations])}


def pose_frames(numbers: dict, n_arms: int, tf) -> list[Frame]:
    """The goal frames of :func:`pose_numbers` (numbers or CasADi symbols; independent of
    ``tf``)."""
    pos, rot = (ca.DM(v) if isinstance(v, np.ndarray) else v
                for v in (numbers["goal_pos"], numbers["goal_rot"]))
    return [Frame(pos[3 * a:3 * a + 3], ca.reshape(rot[9 * a:9 * a + 9], 3, 3))
            for a in range(n_arms)]


@dataclass(frozen=True)
class StaticTargets:
    """Targets at the end-effector poses that fixed-base FK gives at θ* (base at the origin).

    Attributes:
        theta_star: θ* for the whole joint vector, rad.
    """

    theta_star: np.ndarray

    moving = False

    def numbers(self, model: FreeFloatingModel) -> dict[str, np.ndarray]:
        """The goal poses (:func:`pose_numbers`) that fixed-base FK gives at θ*."""
        pos, rot = (np.array(a) for a in model.ee_poses(self.theta_star))
        return pose_numbers([pos[:, a] for a in range(model.n_arms)],
                            [rot[:, 3 * a:3 * a + 3] for a in range(model.n_arms)])

    def frames(self, model: FreeFloatingModel, tf) -> list[Frame]:
        """One goal frame per arm (independent of ``tf``)."""
        return pose_frames(self.numbers(model), model.n_arms, tf)

    frames_of = staticmethod(pose_frames)


@dataclass(frozen=True)
class PoseTargets:
    """Targets given as one :class:`Pose` per arm, in Σ_I."""

    poses: tuple[Pose, ...]

    moving = False

    def numbers(self, model: FreeFloatingModel) -> dict[str, np.ndarray]:
        """The poses as :func:`pose_numbers`."""
        return pose_numbers([p.position for p in self.poses], [p.rotation for p in self.poses])

    def frames(self, model: FreeFloatingModel, tf) -> list[Frame]:
        """One goal frame per arm (independent of ``tf``)."""
        return pose_frames(self.numbers(model), model.n_arms, tf)

    frames_of = staticmethod(pose_frames)
