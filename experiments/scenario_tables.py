"""Scenario tables of experiment configs: ``[scenarios.<name>]`` names a bundled scenario with
options, or (with a ``robot`` key) defines a robot and a task as :func:`problems.define` does.
Errors name the field.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from problems.options import make_options
from problems.scenario import ScenarioProblem
from problems.statement import Scenario, statement
from problems.target import Box, Target
from trajopt.pose import Pose
from trajopt.robot import Robot

TASK_KEYS = ("robot", "theta0", "targets", "target", "objective", "orientation", "reactionless",
             "capsule_radius", "capsule_links", "base_box")
TARGET_KEYS = ("position", "grasps", "inertia", "rotation", "rate", "velocity", "boxes",
               "corridor", "corridor_links")
BOX_KEYS = ("half", "center", "rotation", "name", "checked")
ROBOT_KEYS = ("urdf", "base", "mounts", "ee_frames", "acc_limit", "locked_joints", "joints",
              "arm_names", "vel_limit", "continuous_range", "strict")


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
    options, or (with a ``robot`` key) a definition, as in :func:`problems.define`::

        robot = "panda_pair"            # a bundled robot, or a table (see below)
        theta0 = [...]                  # rad
        targets = [...]                 # θ* (rad), or [[...targets]] position = [...] (m),
                                        #   rotation = [[...], [...], [...]]
                                        # or, for a capture, a [...target] table (below)
        objective = "phi_int"           # and orientation, reactionless, capsule_radius,
        capsule_links = [3, 4, 5, 6, 7] #   capsule_links, base_box (omit it: no base checks)
        steps = 50                      # any other key: an option of problems.get

    A robot table holds ``urdf`` (a path) or ``base`` (``mass``, ``inertia``) and ``mounts``
    (a list of ``urdf``, ``prefix``, ``xyz``, ``rpy``), and ``ee_frames``, ``acc_limit`` and the
    optional keywords of :class:`~trajopt.robot.Robot`. A ``target`` table holds the fields of
    :class:`~problems.target.Target` (``position``, ``inertia``, ``rate``, ``velocity``,
    ``rotation``, ``corridor``, ``corridor_links``), ``grasps`` as a list of tables of
    ``position`` and ``rotation`` and ``boxes`` as a list of tables of ``half``, ``center``,
    ``rotation``, ``name`` and ``checked``. Errors name the field.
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
    missing = [k for k in ("theta0",) if k not in task]
    if ("targets" in task) == ("target" in task):
        missing.append("targets (goals) or target (a capture), not both")
    if missing:
        raise ValueError(f"a scenario that defines a robot needs {missing}")
    robot = robot_from_table(name, task.pop("robot"))
    if "target" in task:
        targets = target_from_table(task.pop("target"))
    else:
        targets = _poses("targets", task.pop("targets"))
    objective = task.pop("objective", "phi_int")
    sc = statement(name, robot, task.pop("theta0"), targets, objective,
                   **{"base_box": None, **task})
    make_options(sc.defaults, options)
    return sc, options


def _poses(field: str, value):
    """A list of tables of position and rotation as Poses; any other value unchanged."""
    if isinstance(value, list) and value and all(isinstance(t, dict) for t in value):
        if not all(set(t) == {"position", "rotation"} for t in value):
            raise ValueError(f"{field}: each pose needs exactly position and rotation, got "
                             f"{value!r}")
        return [Pose(t["position"], t["rotation"]) for t in value]
    return value


def target_from_table(value) -> Target:
    """A :class:`~problems.target.Target` from a config's ``target`` table (see
    :func:`from_table`); errors name the field."""
    if not isinstance(value, dict):
        raise ValueError(f"target must be a table, got {value!r}")
    unknown = sorted(set(value) - set(TARGET_KEYS))
    if unknown:
        raise ValueError(f"target: unknown field(s) {unknown}; valid fields: {list(TARGET_KEYS)}")
    for key in ("position", "grasps"):
        if key not in value:
            raise ValueError(f"target: {key} is required")
    fields = dict(value)
    fields["grasps"] = _poses("target.grasps", fields["grasps"])
    boxes = fields.get("boxes", [])
    if not isinstance(boxes, list) or not all(isinstance(b, dict) for b in boxes):
        raise ValueError(f"target.boxes must be a list of tables, got {boxes!r}")
    for i, box in enumerate(boxes):
        wrong = sorted(set(box) - set(BOX_KEYS))
        if wrong or "half" not in box:
            raise ValueError(f"target.boxes[{i}]: needs half; unknown field(s) {wrong}; valid "
                             f"fields: {list(BOX_KEYS)}")
    fields["boxes"] = tuple(Box(**b) for b in boxes)
    return Target(**fields)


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
