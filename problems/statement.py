"""The statement of a planning problem (model §4, §10): what is to be planned, not how.

A :class:`Scenario` holds a robot, its initial joint angles, the task (one goal frame per arm),
the objective and the collision geometry; :func:`statement` checks every field once, naming it,
and is the one way scenarios are made — the bundled ones (:mod:`problems.catalog`) and a user's
(:func:`problems.define`). How a statement becomes expressions is :mod:`problems.transcription`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from problems.robots import load
from problems.target import Target
from problems.tasks import Pose, PoseTargets, StaticTargets
from trajopt.robot import Robot

CAPSULE_RADIUS = 0.07  # m, every link capsule of the bundled robots
BASE_HALF = (0.5, 0.5, 0.5)  # m, half extents of DASR-7's base box (Σ_b, about its origin)


@dataclass(frozen=True)
class Scenario:
    """The statement of a scenario; :func:`problems.get` and :func:`problems.define` turn it into
    a problem.

    Attributes:
        name: registry name.
        robot: a :class:`~trajopt.robot.Robot`, or the name of a bundled one.
        theta0: initial joint angles, rad.
        task: the goal frames per arm.
        objective: ``"phi_int"`` (Φ_int = ∫₀¹ δφ² dτ, rad²) or ``"tf"`` (execution time, s).
        description: one line for listings.
        orientation: whether the task includes the end-effector orientation.
        capsule_links: links (1-based, per arm) whose capsules are checked; () for none. Link k
            of an arm runs from its joint k to joint k+1 (the end effector for the last).
        capsule_radius: radius of every link capsule, m.
        base_box: half extents of the base box in Σ_b (centred at its origin), m; None skips the
            arm–base checks.
        reactionless: constrain Φ_f ≤ ``phi_f_max``.
        end: Bézier end condition (``"rest"``, or ``"velocity"`` for a capture: the end
            effectors move with the grasp frames at t_f).
        defaults: option defaults of this scenario (overridden by the user's options).
    """

    name: str
    robot: str | Robot
    theta0: np.ndarray
    task: StaticTargets | PoseTargets | Target
    objective: str
    description: str
    orientation: bool = True
    capsule_links: tuple[int, ...] = (3, 4, 5, 6, 7)
    capsule_radius: float = CAPSULE_RADIUS
    base_box: tuple[float, float, float] | None = BASE_HALF
    reactionless: bool = False
    end: str = "rest"
    defaults: dict = field(default_factory=dict)



OBJECTIVES = ("phi_int", "tf")
DEFAULT = object()  # "not given": the default depends on the robot


def statement(name: str, robot: str | Robot, theta0: np.ndarray,
              targets: np.ndarray | Sequence[Pose] | Target, objective: str = "phi_int",
              description: str = "", *, orientation: bool = True, reactionless: bool = False,
              end: str | object = DEFAULT, capsule_radius: float = CAPSULE_RADIUS,
              capsule_links: Sequence[int] | object = DEFAULT,
              base_box: Sequence[float] | None | object = DEFAULT,
              defaults: dict | None = None) -> Scenario:
    """A validated :class:`Scenario` (see :func:`define` for the fields).

    ``robot`` may be a bundled robot's name; then ``capsule_links`` defaults to links 3–7 and
    ``base_box`` to DASR-7's 1 m cube, as in model §4. A :class:`~problems.target.Target` is a
    capture: ``end`` defaults to ``"velocity"`` and the time mode to ``"variable"`` (the
    grasp frames move with the clock).
    """
    r = _robot(robot)
    capture = isinstance(targets, Target)
    if end is DEFAULT:
        end = "velocity" if capture else "rest"
    if capture:
        defaults = {"tf_mode": "variable", **(defaults or {})}
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    theta0 = _joint_vector("theta0", theta0, r)
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {list(OBJECTIVES)}, got {objective!r}")
    for key, flag in (("orientation", orientation), ("reactionless", reactionless)):
        if not isinstance(flag, bool):
            raise ValueError(f"{key} must be True or False, got {flag!r}")
    if end not in ("rest", "velocity"):
        raise ValueError(f"end must be 'rest' or 'velocity', got {end!r}")
    if not (isinstance(capsule_radius, int | float) and not isinstance(capsule_radius, bool)
            and math.isfinite(capsule_radius) and capsule_radius > 0):
        raise ValueError(f"capsule_radius must be a positive finite number (m), got "
                         f"{capsule_radius!r}")
    shortest = min(len(arm.joints) for arm in r.arms)
    if capsule_links is DEFAULT:
        capsule_links = tuple(range(3, shortest + 1))
    links = tuple(capsule_links)
    if any(isinstance(k, bool) or not isinstance(k, int | np.integer) or not 1 <= k <= shortest
           for k in links) or len(set(links)) != len(links):
        raise ValueError(f"capsule_links must be distinct link numbers in 1..{shortest}, got "
                         f"{capsule_links!r}")
    if base_box is DEFAULT:
        base_box = BASE_HALF if isinstance(robot, str) else None
    if base_box is not None:
        box = np.array(base_box, dtype=float) if _numeric(base_box) else np.zeros(0)
        if box.shape != (3,) or not np.all(np.isfinite(box)) or np.any(box <= 0):
            raise ValueError(f"base_box must be None or 3 positive half extents (m), got "
                             f"{base_box!r}")
        base_box = tuple(float(v) for v in box)
    description = description or f"{r.name}: {len(r.arms)} arm(s) to their goals; min {objective}"
    return Scenario(name, robot, theta0, _task(targets, r), objective, description,
                    orientation=orientation, capsule_links=tuple(int(k) for k in links),
                    capsule_radius=float(capsule_radius), base_box=base_box,
                    reactionless=reactionless, end=end, defaults=dict(defaults or {}))


def _robot(robot: str | Robot) -> Robot:
    return robot if isinstance(robot, Robot) else load(robot)


def _numeric(value) -> bool:
    try:
        np.array(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def _joint_vector(field: str, value, robot: Robot) -> np.ndarray:
    """A joint vector within the robot's limits, or ValueError naming the joint."""
    if not _numeric(value):
        raise ValueError(f"{field} must be {robot.n_joints} joint angles (rad), got {value!r}")
    theta = np.array(value, dtype=float)
    if theta.shape != (robot.n_joints,):
        raise ValueError(f"{field} must be {robot.n_joints} joint angles (rad) in the order "
                         f"{list(robot.joint_names)}, got shape {theta.shape}")
    for j, name in enumerate(robot.joint_names):
        if not math.isfinite(theta[j]):
            raise ValueError(f"{field}[{j}] (joint {name!r}) must be finite, got {theta[j]}")
        if not robot.lower[j] <= theta[j] <= robot.upper[j]:
            raise ValueError(f"{field}[{j}] = {theta[j]} rad is outside the limits "
                             f"[{robot.lower[j]}, {robot.upper[j]}] of joint {name!r}")
    return theta


def _task(targets, robot: Robot) -> StaticTargets | PoseTargets | Target:
    """The task of ``targets``: θ*, one Pose per arm, or a task object."""
    if isinstance(targets, Target):
        if len(targets.grasps) != len(robot.arms):
            raise ValueError(f"target.grasps must hold one Pose per arm ({len(robot.arms)}: "
                             f"{[a.name for a in robot.arms]}), got {len(targets.grasps)}")
        return targets
    if isinstance(targets, StaticTargets | PoseTargets):
        return targets
    if isinstance(targets, Pose):
        targets = [targets]
    if isinstance(targets, list | tuple) and targets and all(isinstance(t, Pose)
                                                             for t in targets):
        if len(targets) != len(robot.arms):
            raise ValueError(f"targets must hold one Pose per arm ({len(robot.arms)}: "
                             f"{[a.name for a in robot.arms]}), got {len(targets)}")
        return PoseTargets(tuple(t.checked(f"targets[{i}]") for i, t in enumerate(targets)))
    return StaticTargets(_joint_vector("targets", targets, robot))
