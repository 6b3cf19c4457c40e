"""A robot: a Pinocchio model with a free-flyer root, its arms, end effectors and joint limits."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from trajopt.urdf import check as urdf_check

REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}


@dataclass(frozen=True)
class Arm:
    """One arm: the joint-vector indices that move it and its end-effector frame."""

    name: str
    joints: tuple[int, ...]  # indices into the joint vector θ, root to tip
    ee_frame: int  # Pinocchio frame id of the end effector


class Robot:
    """A tree of revolute joints on a floating base, loaded from URDF by Pinocchio.

    The Pinocchio model has a free-flyer root joint (configuration ``[r_b, quat_xyzw, θ]``,
    velocity ``[v_b, ω_b, θ̇]`` in the base frame Σ_b) and zero gravity.  Joint limits come from
    the URDF (rad, rad/s); the acceleration limit (rad/s²) is not a URDF field and is given here.

    Args:
        urdf: path of the URDF file.
        ee_frames: names of the end-effector frames, one per arm, in arm order.
        acc_limit: joint acceleration bound, rad/s² (scalar or one per joint).
        name: a short name for messages and cache keys.
    """

    def __init__(
        self,
        urdf: str | Path,
        ee_frames: list[str],
        acc_limit: float | np.ndarray,
        name: str | None = None,
    ) -> None:
        self.urdf = Path(urdf)
        self.name = name or self.urdf.stem
        if not self.urdf.is_file():
            raise FileNotFoundError(f"URDF file not found: {self.urdf}")
        urdf_check(self.urdf)
        try:
            model = pin.buildModelFromUrdf(str(self.urdf), pin.JointModelFreeFlyer())
        except (RuntimeError, ValueError) as exc:
            raise ValueError(f"{self.urdf}: cannot be parsed as URDF: {exc}") from exc
        model.gravity = pin.Motion.Zero()
        for i in range(2, model.njoints):
            kind = model.joints[i].shortname()
            if kind not in REVOLUTE:
                raise ValueError(
                    f"{self.urdf}: joint '{model.names[i]}' is {kind}; only revolute joints "
                    "on a floating base are supported"
                )
        self.model = model
        self.data = model.createData()  # scratch for numeric Pinocchio calls; not thread safe
        self.n_joints = model.nv - 6
        self.joint_names = tuple(model.names[i] for i in range(2, model.njoints))
        self.lower = np.array(model.lowerPositionLimit[7:], dtype=float)
        self.upper = np.array(model.upperPositionLimit[7:], dtype=float)
        self.vel_limit = np.array(model.velocityLimit[6:], dtype=float)
        self.acc_limit = np.broadcast_to(np.asarray(acc_limit, dtype=float),
                                         (self.n_joints,)).copy()
        for field, values in (("velocity limit", self.vel_limit),
                              ("acceleration limit", self.acc_limit)):
            bad = ~(np.isfinite(values) & (values > 0))
            if bad.any():
                j = int(np.argmax(bad))
                raise ValueError(f"{self.urdf}: {field} of joint '{self.joint_names[j]}' "
                                 f"must be positive and finite, got {values[j]!r}")
        if not np.all(self.lower < self.upper):
            j = int(np.argmax(~(self.lower < self.upper)))
            raise ValueError(f"{self.urdf}: joint '{self.joint_names[j]}' has lower limit "
                             f"{self.lower[j]!r} not below upper limit {self.upper[j]!r}")
        self.arms = tuple(self._arm(frame) for frame in ee_frames)

    def _arm(self, frame_name: str) -> Arm:
        if not self.model.existFrame(frame_name):
            names = [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]
            raise ValueError(f"{self.urdf}: no end-effector frame '{frame_name}'; "
                             f"body frames: {names}")
        fid = self.model.getFrameId(frame_name)
        chain = []
        joint = self.model.frames[fid].parentJoint
        while joint > 1:
            chain.append(joint - 2)
            joint = self.model.parents[joint]
        return Arm(frame_name.removesuffix("_ee"), tuple(reversed(chain)), fid)

    @property
    def total_mass(self) -> float:
        """Mass of the whole system, kg."""
        return float(sum(self.model.inertias[i].mass for i in range(1, self.model.njoints)))

    def configuration(self, theta: np.ndarray, base_quat_wxyz: np.ndarray | None = None,
                      base_pos: np.ndarray | None = None) -> np.ndarray:
        """Pinocchio configuration vector for joint angles θ (rad) and a base pose in Σ_I."""
        q = np.zeros(self.model.nq)
        q[6] = 1.0
        if base_pos is not None:
            q[:3] = base_pos
        if base_quat_wxyz is not None:
            w, x, y, z = base_quat_wxyz
            q[3:7] = (x, y, z, w)
        q[7:] = theta
        return q

    def __repr__(self) -> str:
        return (f"Robot({self.name!r}, n_joints={self.n_joints}, "
                f"arms={[a.name for a in self.arms]})")
