"""A tumbling target (model §4): a torque-free, force-free rigid body, its shape as boxes, and one
grasp frame per arm, all in the target frame Σ_T (origin at the target's CoM).

**Motion, exactly.** Force-free, the CoM drifts: c(t) = c₀ + v t (Σ_I, m). Torque-free, the
angular momentum L = R I ω (Σ_I) is constant. For an axisymmetric body — principal moments
I_t, I_t, I_s about the symmetry axis e_s (Σ_T) — I⁻¹ = 1/I_t + (1/I_s − 1/I_t) e_s e_sᵀ, so
ω = R⁻¹L/I_t + κ e_s with κ = (1/I_s − 1/I_t) e_s·(I ω) constant, and Ṙ = R[ω]× becomes
Ṙ = [Ω_p]× R + κ R [e_s]× with Ω_p = L/I_t, solved in closed form:

    R(t) = exp(t [Ω_p]×) R₀ exp(t κ [e_s]×)

— the body spins about its symmetry axis at κ while that axis precesses about L at |Ω_p|: the
nutation of a rocket body in a flat spin. A sphere (κ = 0) and a spin about a principal axis
are special cases. A body with three distinct moments has no such closed form (its rates are
Jacobi elliptic functions); :class:`Target` rejects it rather than integrate with an error of
its own. The motion enters the compiled code through :meth:`Target.numbers` (inputs, not
constants); the boxes are the target's geometry, constants of the code like the base box.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from problems.tasks import Frame
from trajopt.pose import Pose

AXISYMMETRY_TOL = 1e-9  # relative difference of two principal moments taken as equal
SMALL_ANGLE_SQ = 1e-8  # rad², below which exp([φ]×) uses its series (error < 1e-25)
MOTION_NUMBERS = {"target_pos": 3, "target_vel": 3, "target_rot": 9, "target_precession": 3,
                  "target_spin": 3}  # name → size, in the order of the compiled kernels' input
MOTION_SIZE = sum(MOTION_NUMBERS.values())


def _vector(field_name: str, value, unit: str) -> np.ndarray:
    try:
        v = np.array(value, dtype=float)
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{field_name} must be 3 finite numbers ({unit}), got {value!r}")
    return v


def _rotation(field_name: str, value) -> np.ndarray:
    if value is None:
        return np.eye(3)
    return Pose(np.zeros(3), value).checked(field_name).rotation


@dataclass(frozen=True)
class Box:
    """A box of the target's shape, in Σ_T.

    Attributes:
        half: half extents along the box's axes, m (positive).
        center: the box's centre in Σ_T, m.
        rotation: the box's axes → Σ_T (default: along Σ_T's).
        name: a label for the clearance rows and figures.
        checked: whether the arms must keep d_safe from it (False: drawn only).
    """

    half: tuple[float, float, float]
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple | None = None
    name: str = "body"
    checked: bool = True

    def __post_init__(self) -> None:
        half = _vector(f"box {self.name!r}: half", self.half, "m")
        if np.any(half <= 0):
            raise ValueError(f"box {self.name!r}: half extents must be positive (m), got "
                             f"{self.half!r}")
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"box name must be a non-empty string, got {self.name!r}")
        if not isinstance(self.checked, bool):
            raise ValueError(f"box {self.name!r}: checked must be True or False, got "
                             f"{self.checked!r}")
        object.__setattr__(self, "half", tuple(half))
        object.__setattr__(self, "center",
                           tuple(_vector(f"box {self.name!r}: center", self.center, "m")))
        rot = _rotation(f"box {self.name!r}: rotation", self.rotation)
        object.__setattr__(self, "rotation", tuple(map(tuple, rot)))

    def contains(self, point: np.ndarray) -> bool:
        """Whether ``point`` (Σ_T, m) lies strictly inside the box (by more than 1 µm)."""
        local = np.array(self.rotation).T @ (np.asarray(point) - np.array(self.center))
        return bool(np.all(np.abs(local) < np.array(self.half) - 1e-6))


@dataclass(frozen=True, eq=False)  # its grasps hold arrays: compare numbers(), not objects
class Target:
    """A torque-free tumbling target with one grasp frame per arm (see the module's text).

    Attributes:
        position: CoM at t = 0 in Σ_I, m.
        grasps: one :class:`~trajopt.pose.Pose` per arm, in Σ_T (z into the target).
        inertia: about the CoM in Σ_T, kg·m²: 3 principal moments along Σ_T's axes or a
            symmetric 3×3 tensor; positive definite, physical (each moment at most the sum
            of the others) and axisymmetric (two equal moments), for the exact motion.
        rotation: Σ_T → Σ_I at t = 0 (default: axes along Σ_I's).
        rate: angular velocity at t = 0 in Σ_T, rad/s.
        velocity: CoM velocity in Σ_I, m/s.
        boxes: the target's shape (:class:`Box`); checked boxes are obstacles.
        corridor: the share of the motion, at its end, in which the last ``corridor_links``
            checked links of each arm may come closer than d_safe to the target: the approach
            to the grasp (0 ≤ corridor < 1).
        corridor_links: how many links of each arm, counted from the end effector, the
            corridor frees.
    """

    position: tuple[float, float, float]
    grasps: tuple[Pose, ...]
    inertia: tuple = (1.0, 1.0, 1.0)
    rotation: tuple | None = None
    rate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    boxes: tuple[Box, ...] = ()
    corridor: float = 0.1
    corridor_links: int = 1
    _inertia: np.ndarray = field(init=False, repr=False, compare=False)

    moving = True

    def __post_init__(self) -> None:
        put = object.__setattr__
        put(self, "position", tuple(_vector("target.position", self.position, "m")))
        put(self, "rate", tuple(_vector("target.rate", self.rate, "rad/s")))
        put(self, "velocity", tuple(_vector("target.velocity", self.velocity, "m/s")))
        put(self, "rotation", tuple(map(tuple, _rotation("target.rotation", self.rotation))))
        put(self, "_inertia", _inertia(self.inertia))
        put(self, "inertia", tuple(map(tuple, self._inertia)))
        boxes = (self.boxes,) if isinstance(self.boxes, Box) else tuple(self.boxes)
        if not all(isinstance(b, Box) for b in boxes):
            raise ValueError(f"target.boxes must be Box objects, got {self.boxes!r}")
        put(self, "boxes", boxes)
        grasps = (self.grasps,) if isinstance(self.grasps, Pose) else self.grasps
        if not isinstance(grasps, list | tuple) or not grasps or not all(
                isinstance(g, Pose) for g in grasps):
            raise ValueError(f"target.grasps must be one Pose per arm (Σ_T), got "
                             f"{self.grasps!r}")
        grasps = tuple(g.checked(f"target.grasps[{i}]") for i, g in enumerate(grasps))
        for i, g in enumerate(grasps):
            for box in boxes:
                if box.contains(g.position):
                    raise ValueError(f"target.grasps[{i}] at {g.position.tolist()} m lies "
                                     f"inside box {box.name!r}: a grasp frame is on or "
                                     f"outside the target's surface")
        put(self, "grasps", grasps)
        c = self.corridor
        if isinstance(c, bool) or not isinstance(c, int | float) or not 0 <= c < 1:
            raise ValueError(f"target.corridor must be a share of the motion in [0, 1), got "
                             f"{c!r}")
        k = self.corridor_links
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 0:
            raise ValueError(f"target.corridor_links must be an integer >= 0, got {k!r}")

    @property
    def obstacles(self) -> tuple[Box, ...]:
        """The checked boxes."""
        return tuple(b for b in self.boxes if b.checked)

    def numbers(self, model=None) -> dict[str, np.ndarray]:
        """The motion's numbers (SI, rad), inputs of the compiled code: ``target_pos`` c₀,
        ``target_vel`` v, ``target_rot`` R₀ (column-major), ``target_precession`` Ω_p (rad/s,
        Σ_I), ``target_spin`` κ e_s (rad/s, Σ_T); and the grasps: ``grasps`` (3 per arm, m,
        Σ_T), ``grasp_rot`` (9 per arm, column-major)."""
        n_arms = len(self.grasps) if model is None else model.n_arms
        if len(self.grasps) != n_arms:
            raise ValueError(f"the target has {len(self.grasps)} grasp frames for {n_arms} "
                             f"arms")
        rot0 = np.array(self.rotation)
        moments, axes = np.linalg.eigh(self._inertia)
        if moments[1] - moments[0] <= moments[2] - moments[1]:  # I_t, I_t, I_s
            i_t, i_s, e_s = (moments[0] + moments[1]) / 2, moments[2], axes[:, 2]
        else:  # I_s, I_t, I_t
            i_t, i_s, e_s = (moments[1] + moments[2]) / 2, moments[0], axes[:, 0]
        momentum_b = self._inertia @ np.array(self.rate)
        return {"target_pos": np.array(self.position),
                "target_vel": np.array(self.velocity),
                "target_rot": rot0.ravel(order="F"),
                "target_precession": rot0 @ momentum_b / i_t,
                "target_spin": (1 / i_s - 1 / i_t) * float(e_s @ momentum_b) * e_s,
                "grasps": np.concatenate([g.position for g in self.grasps]),
                "grasp_rot": np.concatenate([g.rotation.ravel(order="F") for g in self.grasps])}

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """R(t) (Σ_T → Σ_I) and c(t) (m, Σ_I) at time t (s)."""
        rot, pos = pose_of(self.numbers(), t)
        return np.array(rot), np.array(pos).ravel()

    def frames(self, model, tf) -> list:
        """Each arm's grasp frame at time ``tf``: pose and the grasp point's linear velocity."""
        return self.frames_of(self.numbers(model), model.n_arms, tf)

    @staticmethod
    def frames_of(numbers: dict, n_arms: int, tf) -> list:
        """The grasp frames at time ``tf`` from :meth:`numbers` (numbers or CasADi symbols)."""
        v = _symbols(numbers)
        rot, pos = pose_of(v, tf)
        omega = v["target_precession"] + rot @ v["target_spin"]  # rad/s, Σ_I
        out = []
        for a in range(n_arms):
            arm = rot @ v["grasps"][3 * a:3 * a + 3]
            out.append(Frame(pos + arm, rot @ ca.reshape(v["grasp_rot"][9 * a:9 * a + 9], 3, 3),
                             v["target_vel"] + ca.cross(omega, arm)))
        return out


def _inertia(value) -> np.ndarray:
    """The inertia tensor of ``value`` (3 moments or 3×3), checked."""
    try:
        inertia = np.array(value, dtype=float)
    except (TypeError, ValueError):
        inertia = np.zeros(0)
    if inertia.shape == (3,):
        inertia = np.diag(inertia)
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise ValueError(f"target.inertia must be 3 principal moments or a 3x3 tensor "
                         f"(kg·m²), got {value!r}")
    scale = np.abs(inertia).max()
    if scale == 0 or np.abs(inertia - inertia.T).max() > 1e-12 * scale:
        raise ValueError(f"target.inertia must be symmetric and non-zero, got "
                         f"{inertia.tolist()!r}")
    moments = np.linalg.eigvalsh(inertia)
    if moments[0] <= 0:
        raise ValueError(f"target.inertia must be positive definite; its principal moments "
                         f"are {moments.tolist()} kg·m²")
    if moments[2] > moments[0] + moments[1] + 1e-12 * scale:
        raise ValueError(f"target.inertia is not a rigid body's: its largest moment "
                         f"{moments[2]} exceeds the sum of the others ({moments.tolist()} "
                         f"kg·m²)")
    if min(moments[1] - moments[0], moments[2] - moments[1]) > AXISYMMETRY_TOL * moments[2]:
        raise ValueError(f"target.inertia must be axisymmetric (two equal principal moments) "
                         f"for the exact torque-free motion; its moments are "
                         f"{moments.tolist()} kg·m²")
    return (inertia + inertia.T) / 2


def _symbols(numbers: dict) -> dict:
    return {k: ca.DM(x) if isinstance(x, np.ndarray) else x for k, x in numbers.items()}


def rotation_exp(phi):
    """exp([φ]×) (Rodrigues) for a rotation vector φ (rad); numbers or CasADi symbols, smooth
    at φ = 0."""
    angle_sq = ca.dot(phi, phi)
    angle = ca.sqrt(ca.fmax(angle_sq, SMALL_ANGLE_SQ))
    small = angle_sq < SMALL_ANGLE_SQ
    sinc = ca.if_else(small, 1 - angle_sq / 6 + angle_sq**2 / 120, ca.sin(angle) / angle)
    cosc = ca.if_else(small, 0.5 - angle_sq / 24 + angle_sq**2 / 720,
                      (1 - ca.cos(angle)) / angle**2)
    k = ca.skew(phi)
    return ca.DM.eye(3) + sinc * k + cosc * (k @ k)


def pose_of(numbers: dict, t) -> tuple:
    """R(t) (Σ_T → Σ_I) and c(t) (m, Σ_I) from :meth:`Target.numbers` (numbers or CasADi
    symbols, t in s)."""
    v = _symbols(numbers)
    rot0 = ca.reshape(v["target_rot"], 3, 3)
    rot = rotation_exp(v["target_precession"] * t) @ rot0 @ rotation_exp(v["target_spin"] * t)
    return rot, v["target_pos"] + v["target_vel"] * t


def motion_vector(numbers: dict):
    """The motion's numbers end to end (:data:`MOTION_SIZE`), in the order of
    :data:`MOTION_NUMBERS`."""
    return ca.vertcat(*[_symbols(numbers)[k] for k in MOTION_NUMBERS])


def motion_numbers(vector) -> dict:
    """The inverse of :func:`motion_vector`: name → slice of ``vector``."""
    out, at = {}, 0
    for name, size in MOTION_NUMBERS.items():
        out[name] = vector[at:at + size]
        at += size
    return out
