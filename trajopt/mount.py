"""Mount arm URDFs on a spacecraft base of one's own: one URDF, one robot.

``mount_arms(Base(...), [Mount(urdf, prefix, xyz, rpy), ...])`` writes a URDF whose root link is
the base (its frame is Σ_b, its CoM at the origin) and in which each arm's links and joints are
copied with the arm's prefix before every name, its root link fixed to the base at the mount pose.
Load the result with :class:`trajopt.robot.Robot` (end-effector frames, locked joints and joint
names then carry the prefixes).

Only what the planner uses is kept: links with their inertia, joints with their placement, axis,
limits and mimic tags. Visual and collision meshes, materials, transmissions and simulator tags are
dropped (the planner checks its own capsules).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trajopt import files
from trajopt import urdf as urdf_text


@dataclass(frozen=True)
class Base:
    """A rigid spacecraft base.

    Attributes:
        mass: kg.
        inertia: about the base CoM (the origin of Σ_b), kg·m²: three principal values or a
            symmetric 3×3 matrix, in Σ_b.
        name: link name of the base.
    """

    mass: float
    inertia: Sequence[float] | np.ndarray
    name: str = "base"

    def matrix(self) -> np.ndarray:
        """The 3×3 inertia, validated (symmetric, positive definite)."""
        arr = np.asarray(self.inertia, dtype=float)
        mat = np.diag(arr) if arr.shape == (3,) else arr
        if mat.shape != (3, 3) or not np.all(np.isfinite(mat)) or not np.allclose(mat, mat.T):
            raise ValueError(f"Base.inertia must be 3 principal values or a symmetric 3x3 "
                             f"matrix, got {self.inertia!r}")
        if np.linalg.eigvalsh(mat).min() <= 0:
            raise ValueError(f"Base.inertia must be positive definite, got {self.inertia!r}")
        return mat


@dataclass(frozen=True)
class Mount:
    """One arm URDF fixed to the base.

    Attributes:
        urdf: path of the arm's URDF; its root link is fixed to the base.
        prefix: put before every link and joint name of the arm (e.g. ``"a_"``); distinct per arm.
        xyz: position of the arm's root link frame in Σ_b, m.
        rpy: its orientation in Σ_b as URDF roll, pitch, yaw (fixed axes x, y, z), rad.
    """

    urdf: str | Path
    prefix: str
    xyz: Sequence[float] = (0.0, 0.0, 0.0)
    rpy: Sequence[float] = (0.0, 0.0, 0.0)


DROPPED_IN_LINK = ("visual", "collision")


def mount_arms(base: Base, mounts: Sequence[Mount], path: str | Path,
               name: str = "spacecraft") -> Path:
    """Write the URDF of ``base`` carrying the ``mounts`` to ``path`` (atomically: parallel
    processes may write the same file); returns the path."""
    if not (isinstance(base.mass, int | float) and math.isfinite(base.mass) and base.mass > 0):
        raise ValueError(f"Base.mass must be a positive finite number (kg), got {base.mass!r}")
    inertia = base.matrix()
    if not mounts:
        raise ValueError("mounts must hold at least one Mount")
    prefixes = [m.prefix for m in mounts]
    if len(set(prefixes)) != len(prefixes) or not all(prefixes):
        raise ValueError(f"Mount prefixes must be distinct and non-empty, got {prefixes}")
    for prefix in prefixes:  # they begin URDF link and joint names: letters, digits, _ - .
        if not isinstance(prefix, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.-]*", prefix):
            raise ValueError(f"Mount prefix {prefix!r}: must be letters, digits, '_', '-' or "
                             "'.', starting with a letter or '_'")
    robot = ET.Element("robot", name=name)
    link = ET.SubElement(robot, "link", name=base.name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=repr(float(base.mass)))
    ET.SubElement(inertial, "inertia", **{
        key: repr(float(inertia[i, j])) for key, (i, j) in
        {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2),
         "izz": (2, 2)}.items()})
    for mount in mounts:
        robot.extend(_arm_elements(base.name, mount))
    ET.indent(robot)
    out = Path(path)
    files.atomic_text(out, '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode")
                      + "\n")
    return out


def _arm_elements(base_link: str, mount: Mount) -> list[ET.Element]:
    """The arm's links and joints, renamed with the prefix, and its mount joint."""
    src = Path(mount.urdf)
    for field, values in (("xyz", mount.xyz), ("rpy", mount.rpy)):
        arr = np.asarray(values, dtype=float)
        if arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"Mount {mount.prefix!r}: {field} must be 3 finite numbers, "
                             f"got {values!r}")
    try:
        root = urdf_text.read(src)
    except OSError as exc:
        raise ValueError(f"{src}: cannot be read as URDF: {exc}") from exc
    links = [e for e in root if e.tag == "link"]
    joints = [e for e in root if e.tag == "joint"]
    children = {j.find("child").get("link") for j in joints if j.find("child") is not None}
    roots = [e.get("name") for e in links if e.get("name") not in children]
    if len(roots) != 1:
        raise ValueError(f"{src}: an arm URDF needs exactly one root link, found {roots}")
    p = mount.prefix
    out = []
    for element in links + joints:
        element.set("name", p + element.get("name"))
        for child in list(element):
            if element.tag == "link" and child.tag in DROPPED_IN_LINK:
                element.remove(child)
            elif child.tag in ("parent", "child"):
                child.set("link", p + child.get("link"))
            elif child.tag == "mimic":
                child.set("joint", p + child.get("joint"))
        out.append(element)
    joint = ET.Element("joint", name=f"{p}mount", type="fixed")
    ET.SubElement(joint, "parent", link=base_link)
    ET.SubElement(joint, "child", link=p + roots[0])
    ET.SubElement(joint, "origin", xyz=" ".join(repr(float(v)) for v in mount.xyz),
                  rpy=" ".join(repr(float(v)) for v in mount.rpy))
    out.append(joint)
    return out
