"""The robots of SPEC §2 as URDF files, loaded as :class:`trajopt.robot.Robot`."""

from __future__ import annotations

import math
from pathlib import Path

from trajopt.robot import Robot

HERE = Path(__file__).resolve().parent
ACC_LIMIT = 1.0 * math.pi / 180.0  # rad/s², every joint

# name -> (URDF stem, end-effector frames)
ROBOTS: dict[str, tuple[str, list[str]]] = {
    "dasr7": ("dasr7", ["a_ee", "b_ee"]),
    "single_arm": ("single_arm", ["a_ee"]),
    "planar2": ("planar2", ["a_ee"]),
}


def names() -> list[str]:
    """Names of the bundled robots."""
    return list(ROBOTS)


def load(name: str) -> Robot:
    """Load a bundled robot by name (see :func:`names`)."""
    if name not in ROBOTS:
        raise ValueError(f"unknown robot {name!r}; valid robots: {names()}")
    stem, frames = ROBOTS[name]
    return Robot(HERE / f"{stem}.urdf", frames, ACC_LIMIT, name=name)
