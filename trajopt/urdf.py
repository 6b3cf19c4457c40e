"""Checks of a URDF's numbers before Pinocchio loads it.

Pinocchio's URDF parser reports bad values (``mass="abc"``) only on stderr and loads the link
without them, and it accepts negative masses and zero joint axes. :func:`check` reads the XML
itself and raises a ValueError naming the file, the link or joint, and the field.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
LIMITS = ("lower", "upper", "velocity", "effort")


def read(path: str | Path) -> ET.Element:
    """The checked XML tree of a URDF file (see :func:`check`); a FileNotFoundError for a path
    that is not a regular file (a FIFO or a device would be read forever)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"URDF file not found (or not a regular file): {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as error:
        raise ValueError(f"{path}: not well-formed XML: {error}") from None
    check(root, path)
    return root


def check(root: ET.Element, path: str | Path) -> None:
    """Validate the links' inertial values and the joints' origins, axes and limits of the URDF
    tree ``root`` read from ``path`` (named in the errors)."""
    if root.tag != "robot":
        raise ValueError(f"{path}: the root element is <{root.tag}>, not <robot>")
    total_mass = 0.0
    for link in root.iter("link"):
        where = f"{path}: link '{link.get('name')}'"
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = inertial.find("mass")
        if mass is not None:
            total_mass += _numbers(mass, "value", 1, f"{where}: inertial mass", minimum=0.0)[0]
        inertia = inertial.find("inertia")
        if inertia is not None:
            values = {name: _numbers(inertia, name, 1, f"{where}: inertia {name}",
                                     minimum=0.0 if name in ("ixx", "iyy", "izz") else -math.inf,
                                     default="0")[0] for name in INERTIA}
            _physical_inertia(values, f"{where}: inertia")
        _origin(inertial, f"{where}: inertial origin")
    if total_mass <= 0.0:
        raise ValueError(f"{path}: the robot has no mass (every link's inertial mass is 0 or "
                         f"missing), so its momentum, and the base's motion, are undefined")
    for joint in root.iter("joint"):
        where = f"{path}: joint '{joint.get('name')}'"
        _origin(joint, f"{where}: origin")
        axis = joint.find("axis")
        if axis is not None and joint.get("type") != "fixed":  # a fixed joint's axis is unused
            xyz = _numbers(axis, "xyz", 3, f"{where}: axis xyz", default="1 0 0")
            if math.hypot(*xyz) == 0.0:
                raise ValueError(f"{where}: axis xyz must not be zero, got {axis.get('xyz')!r}")
        limit = joint.find("limit")
        if limit is not None:
            for name in LIMITS:
                if limit.get(name) is not None:
                    _numbers(limit, name, 1, f"{where}: limit {name}",
                             minimum=0.0 if name in ("velocity", "effort") else -math.inf)


def _physical_inertia(values: dict[str, float], where: str) -> None:
    """A rotational inertia that a rigid body can have: positive semi-definite, and its
    principal moments obey the triangle inequalities (each at most the sum of the other two;
    an all-zero inertia, a point mass, passes). The tolerance, 1e-9 of the trace, lets the
    rounding of a URDF's printed digits pass."""
    m = np.array([[values["ixx"], values["ixy"], values["ixz"]],
                  [values["ixy"], values["iyy"], values["iyz"]],
                  [values["ixz"], values["iyz"], values["izz"]]])
    moments = np.linalg.eigvalsh(m)
    slack = 1e-9 * max(float(np.trace(m)), 0.0)
    shown = ", ".join(f"{k}={v!r}" for k, v in values.items())
    if moments[0] < -slack:
        raise ValueError(f"{where} ({shown}) is not positive semi-definite: its principal "
                         f"moments are {moments.tolist()!r}")
    if moments[2] > moments[0] + moments[1] + slack:
        raise ValueError(f"{where} ({shown}) breaks the triangle inequality: its largest "
                         f"principal moment {moments[2]!r} exceeds the sum of the other two "
                         f"{moments[0] + moments[1]!r}")


def _origin(element: ET.Element, where: str) -> None:
    origin = element.find("origin")
    if origin is not None:
        for name in ("xyz", "rpy"):
            _numbers(origin, name, 3, f"{where} {name}", default="0 0 0")


def _numbers(element: ET.Element, name: str, count: int, where: str,
             minimum: float = -math.inf, default: str | None = None) -> list[float]:
    """The ``count`` finite numbers ≥ ``minimum`` of attribute ``name``; a ValueError if not."""
    text = element.get(name, default)
    try:
        values = [float(v) for v in (text or "").split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) and v >= minimum for v in values):
        kind = "a finite number" if count == 1 else f"{count} finite numbers"
        bound = f" >= {minimum:g}" if math.isfinite(minimum) else ""
        raise ValueError(f"{where} must be {kind}{bound}, got {text!r}")
    return values


def continuous_as_revolute(root: ET.Element, limit: float) -> str:
    """The URDF text of the tree ``root`` with every continuous joint made revolute in
    [−limit, limit] (rad); ``root`` is changed in place.

    Pinocchio models a continuous joint with two configuration entries (cos θ, sin θ); as a
    revolute joint it has one, θ, like every other joint of the planner.
    """
    for joint in root.iter("joint"):
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        lim = joint.find("limit")
        if lim is None:
            lim = ET.SubElement(joint, "limit", effort="0")
        lim.set("lower", repr(-limit))
        lim.set("upper", repr(limit))
    return ET.tostring(root, encoding="unicode")
