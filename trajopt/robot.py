"""A robot: a Pinocchio model with a free-flyer root, its arms, end effectors and joint limits.

Real URDFs carry more than arms: gripper fingers (prismatic), heads and torso joints, continuous
joints. :class:`Robot` locks the joints it is told to (Pinocchio's reduced model, at their neutral
value or a given one) and reads continuous joints as revolute joints with a documented range, so
that θ holds one angle per moving joint; or plans the joints it is given (``joints=``) and locks
the rest. A joint that moves but belongs to no arm is warned about (an error with
``strict=True``): it is usually one that should have been locked.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from trajopt import urdf as urdf_text
from trajopt.pose import Pose

REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
CONTINUOUS_RANGE = math.pi  # rad: a continuous joint moves in [−π, π] unless told otherwise


class UnassignedJointWarning(UserWarning):
    """A joint moves but no end-effector frame lies below it (see :class:`Robot`)."""


@dataclass(frozen=True)
class Arm:
    """One arm: the joint-vector indices that move it and its end-effector frame."""

    name: str
    joints: tuple[int, ...]  # indices into the joint vector θ, root to tip
    ee_frame: int  # Pinocchio frame id of the end effector


class Robot:
    """A tree of revolute joints on a floating base, loaded from URDF by Pinocchio.

    The URDF's root link is the base; its frame is Σ_b.  The Pinocchio model has a free-flyer
    root joint (configuration ``[r_b, quat_xyzw, θ]``, velocity ``[v_b, ω_b, θ̇]`` in Σ_b) and zero
    gravity.  Joint limits come from the URDF (rad, rad/s); the acceleration limit (rad/s²) is not
    a URDF field and is given here.

    Args:
        urdf: path of the URDF file.
        ee_frames: names of the end-effector frames (any Pinocchio frame: a link or a fixed
            joint's frame), one per arm, in arm order.
        acc_limit: joint acceleration bound, rad/s² (scalar or one per moving joint).
        locked_joints: joints held fixed and removed from θ (grippers, heads, torso lifts): a
            sequence of joint names, held at their neutral value (0), or a mapping from name to
            the value to hold (rad or m).
        joints: the joints to plan, by name; every other joint is locked (at 0, or at its value
            in a ``locked_joints`` mapping). Default: every joint that ``locked_joints`` leaves.
        name: a short name for messages and cache keys (default: the file's stem).
        arm_names: one short name per arm (default: each end-effector frame's name without a
            trailing ``_ee``); they label the per-arm columns of the metrics.
        vel_limit: joint rate bound, rad/s (scalar or one per moving joint), replacing the URDF's
            velocity limits (which are often an arm's hardware limits, not a planning bound).
        continuous_range: a continuous joint (no position limits in URDF) moves as a revolute
            joint in [−continuous_range, +continuous_range], rad (default π: one turn).
        strict: a joint that moves but belongs to no arm (no end-effector frame below it) is an
            error instead of an :class:`UnassignedJointWarning`.

    A prismatic, planar, spherical or floating joint that is not locked is an error; so are
    unknown names in ``locked_joints`` and a missing end-effector frame (the message lists the
    valid names).
    """

    def __init__(
        self,
        urdf: str | Path,
        ee_frames: Sequence[str],
        acc_limit: float | np.ndarray,
        *,
        locked_joints: Sequence[str] | Mapping[str, float] = (),
        name: str | None = None,
        arm_names: Sequence[str] | None = None,
        vel_limit: float | np.ndarray | None = None,
        continuous_range: float = CONTINUOUS_RANGE,
        joints: Sequence[str] | None = None,
        strict: bool = False,
    ) -> None:
        self.urdf = Path(urdf)
        self.name = name or self.urdf.stem
        if not self.urdf.is_file():
            raise FileNotFoundError(f"URDF file not found: {self.urdf}")
        if not (isinstance(continuous_range, int | float) and math.isfinite(continuous_range)
                and 0 < continuous_range):
            raise ValueError(f"continuous_range must be a positive finite number (rad), got "
                             f"{continuous_range!r}")
        xml = urdf_text.continuous_as_revolute(urdf_text.read(self.urdf), float(continuous_range))
        try:
            model = pin.buildModelFromXML(xml, pin.JointModelFreeFlyer())
        except (RuntimeError, ValueError) as exc:
            raise ValueError(f"{self.urdf}: cannot be parsed as URDF: {exc}") from exc
        if joints is not None:
            locked_joints = self._all_but(model, joints, locked_joints)
        model = self._locked(model, locked_joints)
        model.gravity = pin.Motion.Zero()
        for i in range(2, model.njoints):
            kind = model.joints[i].shortname()
            if kind in PRISMATIC:
                raise ValueError(
                    f"{self.urdf}: joint '{model.names[i]}' is prismatic ({kind}); only revolute "
                    f"joints move here: lock it with locked_joints=[{model.names[i]!r}, ...]")
            if kind not in REVOLUTE:
                raise ValueError(
                    f"{self.urdf}: joint '{model.names[i]}' is {kind}; only revolute and "
                    "continuous joints move on a floating base: lock it with locked_joints")
        self.model = model
        self.data = model.createData()  # scratch for numeric Pinocchio calls; not thread safe
        self.n_joints = model.nv - 6
        self.joint_names = tuple(model.names[i] for i in range(2, model.njoints))
        self.lower = np.array(model.lowerPositionLimit[7:], dtype=float)
        self.upper = np.array(model.upperPositionLimit[7:], dtype=float)
        self.vel_limit = np.array(model.velocityLimit[6:], dtype=float)
        if vel_limit is not None:
            self.vel_limit = self._per_joint("vel_limit", vel_limit)
        self.acc_limit = self._per_joint("acc_limit", acc_limit)
        for field, values in (("velocity limit", self.vel_limit),
                              ("acceleration limit", self.acc_limit)):
            bad = ~(np.isfinite(values) & (values > 0))
            if bad.any():
                j = int(np.argmax(bad))
                hint = "vel_limit" if field == "velocity limit" else "acc_limit"
                raise ValueError(f"{self.urdf}: {field} of joint '{self.joint_names[j]}' "
                                 f"must be positive and finite, got {values[j]!r} (set it "
                                 f"with {hint}=...)")
        if not np.all(self.lower < self.upper):
            j = int(np.argmax(~(self.lower < self.upper)))
            raise ValueError(f"{self.urdf}: joint '{self.joint_names[j]}' has lower limit "
                             f"{self.lower[j]!r} not below upper limit {self.upper[j]!r}")
        if isinstance(ee_frames, str) or not len(ee_frames):
            raise ValueError(f"ee_frames must be a non-empty list of frame names, got "
                             f"{ee_frames!r}")
        if arm_names is None:
            arm_names = [frame.removesuffix("_ee") for frame in ee_frames]
        if isinstance(arm_names, str) or len(arm_names) != len(ee_frames) \
                or len(set(arm_names)) != len(arm_names):
            raise ValueError(f"arm_names must be {len(ee_frames)} distinct names, one per "
                             f"end-effector frame, got {arm_names!r}")
        self.arms = tuple(self._arm(frame, arm)
                          for frame, arm in zip(ee_frames, arm_names, strict=True))
        on_arms = {j for arm in self.arms for j in arm.joints}
        spare = [name for j, name in enumerate(self.joint_names) if j not in on_arms]
        if spare:
            message = (f"{self.urdf}: joint(s) {spare} move but belong to no arm (no "
                       f"end-effector frame of {list(ee_frames)} lies below them); lock them "
                       f"with locked_joints=[...], or name the joints to plan with joints=[...]")
            if strict:
                raise ValueError(message)
            warnings.warn(message, UnassignedJointWarning, stacklevel=2)

    def _all_but(self, model: pin.Model, joints: Sequence[str],
                 locked: Sequence[str] | Mapping[str, float]) -> dict:
        """The lock mapping that leaves exactly ``joints`` free (values from ``locked``)."""
        if isinstance(joints, str) or not len(joints):
            raise ValueError(f"joints must be a non-empty list of joint names, got {joints!r}")
        valid = [model.names[i] for i in range(2, model.njoints)]
        unknown = [j for j in joints if j not in valid]
        if unknown:
            raise ValueError(f"{self.urdf}: joints names unknown joint(s) {unknown}; the joints "
                             f"are {valid}")
        values = dict(locked) if isinstance(locked, Mapping) else dict.fromkeys(locked)
        both = [j for j in joints if j in values]
        if both:
            raise ValueError(f"{self.urdf}: joint(s) {both} are both in joints and in "
                             f"locked_joints")
        return {name: values.get(name) for name in valid if name not in joints}

    def _locked(self, model: pin.Model, locked: Sequence[str] | Mapping[str, float]) -> pin.Model:
        """``model`` with the ``locked`` joints removed (Pinocchio's reduced model)."""
        if isinstance(locked, str):
            raise ValueError(f"locked_joints must be a list of joint names, got {locked!r}")
        values = dict(locked) if isinstance(locked, Mapping) else dict.fromkeys(locked)
        if not values:
            return model
        valid = [model.names[i] for i in range(2, model.njoints)]
        unknown = [j for j in values if j not in valid]
        if unknown:
            raise ValueError(f"{self.urdf}: locked_joints names unknown joint(s) {unknown}; "
                             f"the joints are {valid}")
        q = pin.neutral(model)
        ids = []
        for joint, value in values.items():
            i = model.getJointId(joint)
            ids.append(i)
            if value is not None:
                if model.joints[i].nq != 1 or not math.isfinite(float(value)):
                    raise ValueError(f"{self.urdf}: locked joint {joint!r} must be held at one "
                                     f"finite value, got {value!r}")
                q[model.joints[i].idx_q] = float(value)
        return pin.buildReducedModel(model, ids, q)

    def _per_joint(self, field: str, value: float | np.ndarray) -> np.ndarray:
        """A per-joint bound from a scalar or an array of one value per moving joint."""
        arr = np.asarray(value, dtype=float)
        if arr.ndim > 1 or arr.size not in (1, self.n_joints):
            raise ValueError(f"{field} must be a number or one value per moving joint "
                             f"({self.n_joints}), got shape {arr.shape}")
        return np.broadcast_to(arr.reshape(-1), (self.n_joints,)).copy()

    def _arm(self, frame_name: str, arm_name: str) -> Arm:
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
        if not chain:
            raise ValueError(f"{self.urdf}: end-effector frame '{frame_name}' is on the base; "
                             "no joint moves it")
        return Arm(arm_name, tuple(reversed(chain)), fid)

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

    def ee_poses(self, theta: np.ndarray) -> list[Pose]:
        """The end effectors' poses at joint angles θ (rad, in the order of
        :attr:`joint_names`) with the base held at the origin of Σ_I (fixed-base forward
        kinematics), one :class:`~trajopt.pose.Pose` per arm: goals for a task."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.n_joints,) or not np.all(np.isfinite(theta)):
            raise ValueError(f"theta must be {self.n_joints} finite joint angles (rad), got "
                             f"shape {theta.shape}")
        data = self.model.createData()  # its own: safe beside other threads
        pin.framesForwardKinematics(self.model, data, self.configuration(theta))
        return [Pose(np.array(data.oMf[arm.ee_frame].translation),
                     np.array(data.oMf[arm.ee_frame].rotation)) for arm in self.arms]

    def __repr__(self) -> str:
        return (f"Robot({self.name!r}, n_joints={self.n_joints}, "
                f"arms={[a.name for a in self.arms]})")

