"""Your own robot, your own task (model §10): ``define(robot, theta0, targets, objective)``, and
the same from an experiment config's scenario table (:func:`from_table`).

Both state the task through :func:`problems.statement.statement`, which checks every field, and
return a :class:`~problems.scenario.ScenarioProblem` like a bundled scenario's.
"""

from __future__ import annotations

import hashlib
import math
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from problems.analysis import SUCCESS
from problems.options import make_options
from problems.scenario import ScenarioProblem
from problems.statement import CAPSULE_RADIUS, DEFAULT, Scenario, statement
from problems.tasks import Pose, PoseTargets
from trajopt.robot import Robot


class UnreachableGoalWarning(UserWarning):
    """A goal Pose that the fixed-base inverse kinematics does not reach (see :func:`define`)."""


def define(robot: Robot, theta0: np.ndarray, targets: np.ndarray | Sequence[Pose],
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
            (in the order of ``robot.arms``).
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


# -- from a config table ---------------------------------------------------------------------

TASK_KEYS = ("robot", "theta0", "targets", "objective", "orientation", "reactionless",
             "capsule_radius", "capsule_links", "base_box")
ROBOT_KEYS = ("urdf", "base", "mounts", "ee_frames", "acc_limit", "locked_joints", "arm_names",
              "vel_limit", "continuous_range")


def is_definition(table: dict) -> bool:
    """Whether a config's scenario table defines a robot and a task (else it names a bundled
    scenario and holds its options)."""
    return "robot" in table


def resolve_paths(table: dict, folder: Path) -> dict:
    """A copy of a definition table with its URDF paths made absolute against ``folder``."""
    out = dict(table)
    robot = out.get("robot")
    if isinstance(robot, dict):
        robot = dict(robot)
        if isinstance(robot.get("urdf"), str):
            robot["urdf"] = str((folder / robot["urdf"]).resolve())
        if isinstance(robot.get("mounts"), list):
            robot["mounts"] = [{**m, "urdf": str((folder / m["urdf"]).resolve())}
                               if isinstance(m, dict) and isinstance(m.get("urdf"), str) else m
                               for m in robot["mounts"]]
        out["robot"] = robot
    return out


def from_table(name: str, table: dict) -> ScenarioProblem:
    """The problem of a config's scenario table ``[scenarios.<name>]``: a bundled scenario with
    options, or (with a ``robot`` key) a definition, as in :func:`define`::

        robot = "panda_pair"            # a bundled robot, or a table (see below)
        theta0 = [...]                  # rad
        targets = [...]                 # θ* (rad), or [[...targets]] position = [...] (m),
                                        #   rotation = [[...], [...], [...]]
        objective = "phi_int"           # and orientation, reactionless, capsule_radius,
        capsule_links = [3, 4, 5, 6, 7] #   capsule_links, base_box (omit it: no base checks)
        steps = 50                      # any other key: an option of problems.get

    A robot table holds ``urdf`` (a path) or ``base`` (``mass``, ``inertia``) and ``mounts``
    (a list of ``urdf``, ``prefix``, ``xyz``, ``rpy``), and ``ee_frames``, ``acc_limit`` and the
    optional keywords of :class:`~trajopt.robot.Robot`. Errors name the field.
    """
    if not is_definition(table):
        from problems import get

        return get(name, **table)
    sc, options = table_statement(name, table)
    return ScenarioProblem(sc, **options)


def table_statement(name: str, table: dict) -> tuple[Scenario, dict]:
    """The statement of a definition table and its remaining (problem) options, checked."""
    task = {k: v for k, v in table.items() if k in TASK_KEYS}
    options = {k: v for k, v in table.items() if k not in TASK_KEYS}
    missing = [k for k in ("theta0", "targets") if k not in task]
    if missing:
        raise ValueError(f"a scenario that defines a robot needs {missing}")
    robot = robot_from_table(name, task.pop("robot"))
    targets = task.pop("targets")
    if isinstance(targets, list) and targets and all(isinstance(t, dict) for t in targets):
        if not all(set(t) == {"position", "rotation"} for t in targets):
            raise ValueError(f"targets: each pose needs exactly position and rotation, got "
                             f"{targets!r}")
        targets = [Pose(t["position"], t["rotation"]) for t in targets]
    objective = task.pop("objective", "phi_int")
    sc = statement(name, robot, task.pop("theta0"), targets, objective,
                   **{"base_box": None, **task})
    make_options(sc.defaults, options)
    return sc, options


def robot_from_table(name: str, value) -> Robot:
    """A robot from a config value: a bundled robot's name, or a table (see :func:`from_table`)."""
    from problems.robots import generated, load
    from trajopt.mount import Base, Mount, mount_arms

    if isinstance(value, str):
        return load(value)
    if not isinstance(value, dict):
        raise ValueError(f"robot must be a bundled robot's name or a table, got {value!r}")
    unknown = sorted(set(value) - set(ROBOT_KEYS))
    if unknown:
        raise ValueError(f"robot: unknown field(s) {unknown}; valid fields: {list(ROBOT_KEYS)}")
    kwargs = {k: v for k, v in value.items() if k not in ("urdf", "base", "mounts",
                                                         "ee_frames", "acc_limit")}
    for key in ("ee_frames", "acc_limit"):
        if key not in value:
            raise ValueError(f"robot: {key} is required")
    if ("urdf" in value) == ("mounts" in value):
        raise ValueError("robot: give either urdf (a path) or base and mounts")
    if "urdf" in value:
        urdf = value["urdf"]
    else:
        base, mounts = value.get("base"), value["mounts"]
        if not isinstance(base, dict) or set(base) != {"mass", "inertia"}:
            raise ValueError(f"robot.base must be a table of mass and inertia, got {base!r}")
        if not isinstance(mounts, list) or not all(isinstance(m, dict) for m in mounts):
            raise ValueError(f"robot.mounts must be a list of tables, got {mounts!r}")
        try:
            arms = [Mount(**m) for m in mounts]
        except TypeError as error:
            raise ValueError(f"robot.mounts: {error}; fields: urdf, prefix, xyz, rpy") from None
        digest = hashlib.sha256(repr(sorted(value.items())).encode()).hexdigest()[:12]
        urdf = mount_arms(Base(**base), arms, generated(f"{name}_{digest}"), name=name)
    return Robot(urdf, value["ee_frames"], value["acc_limit"], name=name, **kwargs)
