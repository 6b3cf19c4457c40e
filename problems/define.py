"""Your own robot, your own task (model §10): ``define(robot, theta0, targets, objective)``.

It states the task through :func:`problems.statement.statement`, which checks every field, and
returns a :class:`~problems.scenario.ScenarioProblem` like a bundled scenario's. A config's
scenario table states the same (:mod:`experiments.scenario_tables`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np

from problems.analysis import SUCCESS
from problems.scenario import ScenarioProblem
from problems.statement import CAPSULE_RADIUS, DEFAULT, statement
from problems.target import Target
from problems.tasks import Pose, PoseTargets
from trajopt.robot import Robot


class UnreachableGoalWarning(UserWarning):
    """A goal Pose that the fixed-base inverse kinematics does not reach (see :func:`define`)."""


def define(robot: Robot, theta0: np.ndarray, targets: np.ndarray | Sequence[Pose] | Target,
           objective: str = "phi_int", *, name: str | None = None, orientation: bool = True,
           reactionless: bool = False, capsule_radius: float = CAPSULE_RADIUS,
           capsule_links: Sequence[int] | object = DEFAULT,
           base_box: Sequence[float] | None = None, **options) -> ScenarioProblem:
    """A planning problem for any robot, with everything of a bundled scenario (model §8, §10).

    Args:
        robot: a :class:`~trajopt.robot.Robot` (for instance from your URDF, or arms mounted with
            :func:`trajopt.mount.mount_arms`).
        theta0: initial joint angles, rad, in the order of ``robot.joint_names``, within limits.
        targets: either θ*, a whole joint vector (rad): the goals are the end-effector poses
            that fixed-base forward kinematics gives at θ*; or one :class:`Pose` per arm in Σ_I
            (in the order of ``robot.arms``); or a tumbling :class:`~problems.target.Target` to
            capture (its grasp frames met with their velocity at t_f, a variable within the
            option ``tf_bounds``; its checked boxes kept d_safe away).
        objective: ``"phi_int"`` (minimise ∫δφ² dτ, rad²) or ``"tf"`` (minimise the execution
            time, s).
        name: a label for tables and file names (default: ``<robot name>_<objective>``).
        orientation: whether the goals include the end-effector orientation (else position only).
        reactionless: also require Φ_f ≤ ``phi_f_max`` (an option, default 0.1°).
        capsule_radius: radius of every checked link capsule, m.
        capsule_links: links of each arm whose capsules are checked (1-based; link k runs from
            joint k to joint k+1, the last to the end effector); default: every link but the two
            next to the mount; () checks none.
        base_box: half extents (m) of a box in Σ_b, centred at the base frame's origin, checked
            against every capsule; None (default) skips arm–base checks.
        **options: as for :func:`problems.get` (see :class:`problems.options.Options`):
            formulation, base, degree, steps, tolerances, d_safe, check_times, ...

    Raises:
        ValueError: naming the field and the value, before anything is built.

    Warns:
        UnreachableGoalWarning: for Pose goals, when the fixed-base inverse kinematics (the
            default guess's) misses one by more than the success thresholds; the warning names
            the arm, the miss in mm and degrees and the joints it left on a limit, before any
            solve. (The floating base moves the reach a little, so this is a warning.)
    """
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be a trajopt.robot.Robot, got {robot!r}")
    name = f"{robot.name}_{objective}" if name is None else name
    sc = statement(name, robot, theta0, targets, objective, orientation=orientation,
                   reactionless=reactionless, capsule_radius=capsule_radius,
                   capsule_links=capsule_links, base_box=base_box)
    problem = ScenarioProblem(sc, **options)
    if isinstance(sc.task, PoseTargets):
        _check_reach(problem)
    return problem


def _check_reach(problem: ScenarioProblem) -> None:
    """Warn of every goal Pose that the fixed-base IK misses (:class:`UnreachableGoalWarning`)."""
    misses = []
    for arm, miss in problem.fixed_base_ik()[1]["arms"].items():
        if miss["e_p"] > SUCCESS["position"] or miss["e_o"] > SUCCESS["orientation"]:
            limits = f"; {miss['at_limit']} at a limit" if miss["at_limit"] else ""
            misses.append(f"arm {arm}: the fixed-base IK misses its goal by "
                          f"{miss['e_p'] * 1e3:.1f} mm and {math.degrees(miss['e_o']):.2f}°"
                          f"{limits}")
    if misses:
        warnings.warn(f"{problem.name}: goal out of reach? " + "; ".join(misses)
                      + f" (success needs {SUCCESS['position'] * 1e3:g} mm and "
                      f"{math.degrees(SUCCESS['orientation']):g}°)", UnreachableGoalWarning,
                      stacklevel=3)
