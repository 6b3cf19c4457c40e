"""The robots of model §2 as URDF files, and arms of ``example-robot-data`` on a spacecraft,
loaded as :class:`trajopt.robot.Robot`.

Bundled (``load(name)``): ``dasr7``, ``single_arm``, ``planar2``. With the optional
``example-robot-data`` package (``pip install -e ".[robots]"``) also ``panda_pair`` (two Franka
Panda arms on a spacecraft, fingers locked) and ``kinova`` (a Kinova Jaco 2 arm, three continuous
joints, on the same spacecraft).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

from trajopt.codegen import cache_dir
from trajopt.mount import Base, Mount, mount_arms
from trajopt.robot import Robot

HERE = Path(__file__).resolve().parent
ACC_LIMIT = 1.0 * math.pi / 180.0  # rad/s², every joint
VEL_LIMIT = 6.0 * math.pi / 180.0  # rad/s, the planning bound of the arms of example-robot-data

# name -> (URDF stem, end-effector frames)
ROBOTS: dict[str, tuple[str, list[str]]] = {
    "dasr7": ("dasr7", ["a_ee", "b_ee"]),
    "single_arm": ("single_arm", ["a_ee"]),
    "planar2": ("planar2", ["a_ee"]),
}

# A 150 kg spacecraft, a 0.8 m cube (inertia m s²/6 about each axis), for the arms of
# example-robot-data; arms on its +x face with their z axis along base +x (as DASR-7's).
SPACECRAFT = Base(mass=150.0, inertia=(16.0, 16.0, 16.0))
SPACECRAFT_HALF = (0.4, 0.4, 0.4)  # m, half extents of the base box
MOUNT_RPY = (0.0, math.pi / 2, 0.0)
PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


def example_robot_data(relative: str) -> Path:
    """Path of a file shipped by the ``example-robot-data`` package (its ``robots/`` folder)."""
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise ValueError("this robot needs the optional package example-robot-data: "
                         "pip install -e \".[robots]\" (or pip install example-robot-data)") \
            from None
    path = Path(dist.locate_file(f"cmeel.prefix/share/example-robot-data/robots/{relative}"))
    if not path.is_file():
        raise ValueError(f"example-robot-data {dist.version} has no {relative}")
    return path


def generated(stem: str) -> Path:
    """Where a URDF composed at run time is written: beside the compiled kernels' cache."""
    folder = cache_dir().parent / "robots"
    folder.mkdir(parents=True, exist_ok=True)
    return folder / f"{stem}.urdf"


def panda_pair() -> Robot:
    """Two Franka Panda arms (fingers locked) at (0.4, ±0.3, 0) on :data:`SPACECRAFT`; arms
    ``a`` (+y) and ``b`` (−y), end effectors at the hand's tool centre point."""
    panda = example_robot_data("panda_description/urdf/panda.urdf")
    path = mount_arms(SPACECRAFT, [Mount(panda, "a_", (0.4, 0.3, 0.0), MOUNT_RPY),
                                   Mount(panda, "b_", (0.4, -0.3, 0.0), MOUNT_RPY)],
                      generated("panda_pair"), name="panda_pair")
    return Robot(path, ["a_panda_hand_tcp", "b_panda_hand_tcp"], ACC_LIMIT,
                 locked_joints=[p + j for p in ("a_", "b_") for j in PANDA_FINGERS],
                 name="panda_pair", arm_names=["a", "b"], vel_limit=VEL_LIMIT)


def kinova() -> Robot:
    """A Kinova Jaco 2 arm (6 joints, 1, 4 and 6 continuous: ±π) at (0.4, 0, 0) on
    :data:`SPACECRAFT`; arm ``a``, end effector at its end-effector frame."""
    jaco = example_robot_data("kinova_description/robots/kinova.urdf")
    path = mount_arms(SPACECRAFT, [Mount(jaco, "a_", (0.4, 0.0, 0.0), MOUNT_RPY)],
                      generated("kinova"), name="kinova")
    return Robot(path, ["a_j2s6s200_end_effector"], ACC_LIMIT, name="kinova",
                 arm_names=["a"], vel_limit=VEL_LIMIT)


EXTERNAL: dict[str, Callable[[], Robot]] = {"panda_pair": panda_pair, "kinova": kinova}


def names() -> list[str]:
    """Names of the bundled robots (those of example-robot-data included)."""
    return [*ROBOTS, *EXTERNAL]


def load(name: str) -> Robot:
    """Load a bundled robot by name (see :func:`names`)."""
    if name in EXTERNAL:
        return EXTERNAL[name]()
    if name not in ROBOTS:
        raise ValueError(f"unknown robot {name!r}; valid robots: {names()}")
    stem, frames = ROBOTS[name]
    return Robot(HERE / f"{stem}.urdf", frames, ACC_LIMIT, name=name)
